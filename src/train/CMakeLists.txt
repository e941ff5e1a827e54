# dlsd_train: the trainer (data, augmentation, loop, checkpoints) on the CPU engine.
if(NOT TARGET dlsd_cpu OR NOT TARGET dlsd_gt OR NOT EXISTS ${PROJECT_SOURCE_DIR}/src/gt/include/dlsd/gt/gt_io.hpp)
  message(STATUS "train: needs dlsd_cpu and dlsd_gt (with gt_io), skipped")
  return()
endif()
add_library(dlsd_train STATIC augment.cpp data.cpp checkpoint.cpp plot.cpp synthetic.cpp train.cpp)
target_include_directories(dlsd_train PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_train PUBLIC dlsd_core dlsd_net dlsd_cpu
  PRIVATE dlsd_gt dlsd_io opencv_core opencv_imgproc nlohmann_json::nlohmann_json Threads::Threads)
dlsd_enable_warnings(dlsd_train)
