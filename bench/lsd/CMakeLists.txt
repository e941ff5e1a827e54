# bench_lsd: our LSD against OpenCV's cv::createLineSegmentDetector(LSD_REFINE_ADV) on the same
# images in the same run (docs/lsd.md "Speed"). Not a test.
add_executable(bench_lsd bench_lsd.cpp)
target_compile_definitions(bench_lsd PRIVATE DLSD_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_lsd PRIVATE dlsd_lsd dlsd_io opencv_core opencv_imgproc Threads::Threads)
dlsd_enable_warnings(bench_lsd)

# lsd_dump: all outputs bit for bit (hex floats), to diff two builds after a speed change.
add_executable(lsd_dump lsd_dump.cpp)
target_compile_definitions(lsd_dump PRIVATE DLSD_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(lsd_dump PRIVATE dlsd_lsd dlsd_io opencv_core)
dlsd_enable_warnings(lsd_dump)
