# Benchmarks (ctest runs only bench/gpu_check.sh as a dry run). Each bench/<module>/CMakeLists.txt defines its own targets.
find_package(benchmark QUIET)
file(GLOB _dlsd_bench_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${_dlsd_bench_dirs})
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
