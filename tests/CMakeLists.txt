find_package(GTest REQUIRED)

# Shared test support: paths to fixtures and to ../shared/data (tests using the latter must
# GTEST_SKIP when it is absent, so a bare clone still passes).
add_library(dlsd_test_support STATIC support/test_paths.cpp)
target_include_directories(dlsd_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(dlsd_test_support PRIVATE
  DLSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  DLSD_SHARED_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(dlsd_test_support PUBLIC dlsd_core dlsd_io GTest::gtest)

# dlsd_add_test(<name> SOURCES ... [LIBS ...] [LABELS ...])
# One ctest entry per test executable. Label slow tests `slow`: the default run excludes them.
function(dlsd_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE dlsd_test_support GTest::gtest_main ${ARG_LIBS})
  dlsd_enable_warnings(${name})
  add_test(NAME ${name} COMMAND ${name} --gtest_color=no)
  set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT 900
    ENVIRONMENT "DLSD_TEST_BINARY_DIR=${CMAKE_BINARY_DIR}")
endfunction()

file(GLOB _dlsd_test_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${_dlsd_test_dirs})
  if(IS_DIRECTORY ${d} AND EXISTS ${d}/CMakeLists.txt)
    add_subdirectory(${d})
  endif()
endforeach()
