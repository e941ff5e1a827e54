# bench_make_photo: writes an image resized to W x H (the phone-sized inputs of bench/process/run.sh).
add_executable(bench_make_photo make_photo.cpp)
target_link_libraries(bench_make_photo PRIVATE dlsd_io opencv_core opencv_imgproc)
dlsd_enable_warnings(bench_make_photo)
