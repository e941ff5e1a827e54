dlsd_add_test(test_eval_metrics SOURCES test_eval_metrics.cpp LIBS dlsd_eval LABELS eval)
dlsd_add_test(test_eval_reference SOURCES test_eval_reference.cpp LIBS dlsd_eval LABELS eval)
dlsd_add_test(test_eval_homography SOURCES test_eval_homography.cpp LIBS dlsd_eval LABELS eval)
dlsd_add_test(test_eval_vp SOURCES test_eval_vp.cpp LIBS dlsd_eval LABELS eval)
dlsd_add_test(test_eval_protocols SOURCES test_eval_protocols.cpp LIBS dlsd_eval dlsd_io LABELS eval)
# The DeepLSD variants of `deeplsd eval` (needs the CLI and the bundled model).
if(TARGET deeplsd AND EXISTS ${PROJECT_SOURCE_DIR}/models/deeplsd.dlsd)
  add_test(NAME eval_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/eval_cli_test.sh
    $<TARGET_FILE:deeplsd> ${PROJECT_SOURCE_DIR})
  set_tests_properties(eval_cli_test PROPERTIES LABELS "eval;cli" TIMEOUT 900)
endif()
dlsd_add_test(test_eval_manhattan SOURCES test_eval_manhattan.cpp LIBS dlsd_eval LABELS eval)
# VPs from the bundled model's lines and LSD's on the synthetic Manhattan scenes (issue 23).
if(TARGET dlsd AND TARGET dlsd_refine AND EXISTS ${PROJECT_SOURCE_DIR}/models/deeplsd.dlsd)
  dlsd_add_test(test_vp_manhattan_lines SOURCES test_vp_manhattan_lines.cpp LIBS dlsd dlsd_eval dlsd_io
    LABELS eval detector)
endif()
