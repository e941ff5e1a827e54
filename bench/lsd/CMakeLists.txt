# bench_lsd: our LSD against OpenCV's cv::createLineSegmentDetector(LSD_REFINE_ADV) on the same
# images in the same run (docs/lsd.md "Speed"). Not a test.
add_executable(bench_lsd bench_lsd.cpp)
target_compile_definitions(bench_lsd PRIVATE DLSD_BENCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_lsd PRIVATE dlsd_lsd opencv_core opencv_imgproc opencv_imgcodecs Threads::Threads)
dlsd_enable_warnings(bench_lsd)
