dlsd_add_test(test_eval_metrics SOURCES test_eval_metrics.cpp LIBS dlsd_eval LABELS eval)
dlsd_add_test(test_eval_reference SOURCES test_eval_reference.cpp LIBS dlsd_eval LABELS eval)
dlsd_add_test(test_eval_homography SOURCES test_eval_homography.cpp LIBS dlsd_eval LABELS eval)
dlsd_add_test(test_eval_vp SOURCES test_eval_vp.cpp LIBS dlsd_eval LABELS eval)
