# dlsd_eval: the paper's evaluation metrics and protocols (docs/eval.md, deeplsd-facts.md 8).
add_library(dlsd_eval STATIC
  geometry.cpp distances.cpp assignment.cpp line_metrics.cpp homography_est.cpp lbd.cpp vp_metrics.cpp
  york_urban.cpp)
target_include_directories(dlsd_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_eval PUBLIC dlsd_core Eigen3::Eigen
  PRIVATE opencv_core opencv_imgproc opencv_line_descriptor)
dlsd_enable_warnings(dlsd_eval)
