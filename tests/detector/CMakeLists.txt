if(NOT TARGET dlsd OR NOT TARGET dlsd_gt)
  return()
endif()
dlsd_add_test(test_detector SOURCES test_lines_from_fields.cpp test_detector_api.cpp
  LIBS dlsd dlsd_gt dlsd_net dlsd_fields dlsd_lsd LABELS detector)
dlsd_add_test(test_soak SOURCES test_soak.cpp LIBS dlsd dlsd_gt dlsd_net LABELS detector)
# The 1000-detection soak of issue 11 (slow): ctest --test-dir build -L slow
add_test(NAME test_soak_1000 COMMAND test_soak --gtest_color=no)
set_tests_properties(test_soak_1000 PROPERTIES LABELS "slow;soak" TIMEOUT 1800 ENVIRONMENT "DLSD_SOAK_N=1000")
# CLI exit codes and messages on bad input, batch robustness (needs the bundled model).
if(TARGET deeplsd AND EXISTS ${PROJECT_SOURCE_DIR}/models/deeplsd.dlsd)
  add_test(NAME detect_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/detect_cli_test.sh
    $<TARGET_FILE:deeplsd> ${PROJECT_SOURCE_DIR})
  set_tests_properties(detect_cli_test PROPERTIES LABELS "detector;cli" TIMEOUT 300)
endif()
