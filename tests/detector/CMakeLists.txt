if(NOT TARGET dlsd OR NOT TARGET dlsd_gt)
  return()
endif()
dlsd_add_test(test_detector SOURCES test_lines_from_fields.cpp test_detector_api.cpp test_batch.cpp
  LIBS dlsd dlsd_gt dlsd_net dlsd_fields dlsd_lsd dlsd_refine LABELS detector)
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
# Long clean edges of rendered polygons through the bundled model (issue 23); the 4000 px scenes
# are the slow part (ctest -L slow -R long_edges).
if(EXISTS ${PROJECT_SOURCE_DIR}/models/deeplsd.dlsd)
  add_executable(test_long_edges test_long_edges.cpp)
  target_link_libraries(test_long_edges PRIVATE dlsd_test_support GTest::gtest_main dlsd dlsd_gt)
  dlsd_enable_warnings(test_long_edges)
  add_test(NAME test_long_edges COMMAND test_long_edges --gtest_color=no --gtest_filter=-LongEdgesSlow.*)
  add_test(NAME test_long_edges_slow COMMAND test_long_edges --gtest_color=no --gtest_filter=LongEdgesSlow.*)
  set_tests_properties(test_long_edges PROPERTIES LABELS "detector" TIMEOUT 900)
  set_tests_properties(test_long_edges_slow PROPERTIES LABELS "slow;detector" TIMEOUT 3600)
endif()
