# dlsd_gt: pseudo ground truth by homography adaptation (docs/gt.md): the shared DF/AF
# rasterizer, the homography sampler and warps, the HA aggregation and the GT file format.
add_library(dlsd_gt STATIC rasterize.cpp)
target_include_directories(dlsd_gt PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_gt PUBLIC dlsd_core PRIVATE Threads::Threads)
dlsd_enable_warnings(dlsd_gt)
