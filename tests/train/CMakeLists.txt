if(NOT TARGET dlsd_train)
  return()
endif()
dlsd_add_test(test_train SOURCES test_train.cpp LIBS dlsd_train dlsd_gt dlsd_net dlsd_io LABELS train)
target_include_directories(test_train PRIVATE ${PROJECT_SOURCE_DIR}/src)  # train/data.hpp
