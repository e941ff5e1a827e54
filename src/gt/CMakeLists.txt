# dlsd_gt: pseudo ground truth by homography adaptation (docs/gt.md): the shared DF/AF
# rasterizer, the homography sampler and warps, the HA aggregation and the GT file format.
add_library(dlsd_gt STATIC rasterize.cpp paint.cpp homography.cpp ha.cpp detector.cpp gt_io.cpp)
target_include_directories(dlsd_gt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_gt PUBLIC dlsd_core Eigen3::Eigen
  PRIVATE dlsd_io dlsd_lsd opencv_core opencv_imgproc Threads::Threads)
dlsd_enable_warnings(dlsd_gt)
