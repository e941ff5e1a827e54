dlsd_add_test(test_core_io SOURCES test_lines_io.cpp test_pfm.cpp test_lines_fuzz.cpp test_image_fuzz.cpp LIBS dlsd_io LABELS core)
dlsd_add_test(test_memory_plan SOURCES memory_plan_test.cpp LIBS dlsd_memory LABELS core)
# The codecs against OpenCV's imgcodecs (an independent oracle; production code does not link it).
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
dlsd_add_test(test_codec_oracle SOURCES test_codec_oracle.cpp LIBS dlsd_io opencv_core opencv_imgproc opencv_imgcodecs PNG::PNG JPEG::JPEG LABELS core)
dlsd_add_test(test_core_log SOURCES test_log.cpp LABELS core)
add_test(NAME library_hygiene COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/library_hygiene.sh)
set_tests_properties(library_hygiene PROPERTIES LABELS core)
