if(NOT TARGET dlsd OR NOT TARGET dlsd_gt)
  return()
endif()
dlsd_add_test(test_detector SOURCES test_lines_from_fields.cpp test_detector_api.cpp
  LIBS dlsd dlsd_gt dlsd_net LABELS detector)
