# dlsd_core: dependency-free public headers (image, segment, error, log), the log callback and
# the Gaussian blur of the frame.
add_library(dlsd_core STATIC log.cpp gaussian_blur.cpp)
target_include_directories(dlsd_core PUBLIC ${PROJECT_SOURCE_DIR}/include)
target_compile_features(dlsd_core PUBLIC cxx_std_20)
dlsd_enable_warnings(dlsd_core)

# dlsd_io: reading and writing images (the project's codecs on libpng and libjpeg: OpenCV's
# imgcodecs links GDAL, poppler, HDF5... and cost ~0.4 s of start-up, issue 19), PFM fields and
# segment files (JSON). codec.hpp hands pixels over as cv::Mat, hence opencv_core is public.
find_package(JPEG REQUIRED)
find_package(PNG REQUIRED)
add_library(dlsd_io STATIC image_io.cpp codec.cpp codec_png.cpp codec_jpeg.cpp pfm.cpp lines_io.cpp number_rows.cpp)
target_include_directories(dlsd_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_io PUBLIC dlsd_core opencv_core PRIVATE opencv_imgproc
  nlohmann_json::nlohmann_json JPEG::JPEG PNG::PNG)
dlsd_enable_warnings(dlsd_io)

# dlsd_fields: DF/AF helpers shared by detection and refinement (orientation by the image
# gradient). No Vulkan, no network.
add_library(dlsd_fields STATIC orientation.cpp)
target_include_directories(dlsd_fields PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_fields PUBLIC dlsd_core PRIVATE opencv_core opencv_imgproc)
dlsd_enable_warnings(dlsd_fields)

# dlsd_memory: lifetime-based activation memory planning, shared by the Vulkan and CPU engines.
add_library(dlsd_memory STATIC memory_plan.cpp)
target_link_libraries(dlsd_memory PUBLIC dlsd_core)
dlsd_enable_warnings(dlsd_memory)
