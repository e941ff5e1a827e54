if(NOT TARGET dlsd OR NOT TARGET dlsd_gt)
  return()
endif()
dlsd_add_test(test_detector SOURCES test_lines_from_fields.cpp test_detector_api.cpp
  LIBS dlsd dlsd_gt dlsd_net LABELS detector)
dlsd_add_test(test_soak SOURCES test_soak.cpp LIBS dlsd dlsd_gt dlsd_net LABELS detector)
# The 1000-detection soak of issue 11 (slow): ctest --test-dir build -L slow
add_test(NAME test_soak_1000 COMMAND test_soak --gtest_color=no)
set_tests_properties(test_soak_1000 PROPERTIES LABELS "slow;soak" TIMEOUT 1800 ENVIRONMENT "DLSD_SOAK_N=1000")
