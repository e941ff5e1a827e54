# bench_cpu_stages: the CPU stages of detection (everything after the network) per image, with
# the per-image count of full-size planes allocated (bench/detector/run.sh runs it against a
# baseline binary).
if(TARGET dlsd)
  add_executable(bench_cpu_stages bench_cpu_stages.cpp)
  target_link_libraries(bench_cpu_stages PRIVATE dlsd dlsd_io opencv_core opencv_imgproc)
  dlsd_enable_warnings(bench_cpu_stages)
endif()
