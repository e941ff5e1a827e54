# dlsd_eval: the paper's evaluation metrics and protocols (docs/eval.md, deeplsd-facts.md 8).
add_library(dlsd_eval STATIC
  geometry.cpp distances.cpp assignment.cpp line_metrics.cpp homography_est.cpp lbd.cpp vp_metrics.cpp
  york_urban.cpp detectors.cpp protocols.cpp runner.cpp report.cpp manhattan.cpp)
target_include_directories(dlsd_eval PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_eval PUBLIC dlsd_core Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE dlsd_io dlsd_gt dlsd_lsd dlsd_refine opencv_core opencv_imgproc opencv_line_descriptor)
dlsd_enable_warnings(dlsd_eval)
