add_executable(bench_gt bench_gt.cpp)
target_link_libraries(bench_gt PRIVATE dlsd_gt dlsd_io)
target_compile_definitions(bench_gt PRIVATE DLSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dlsd_enable_warnings(bench_gt)
