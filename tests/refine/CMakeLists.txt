dlsd_add_test(refine_vp_test SOURCES test_vp.cpp LIBS dlsd_refine LABELS refine)
dlsd_add_test(refine_synthetic_test SOURCES test_synthetic.cpp LIBS dlsd_refine dlsd_gt LABELS refine)
dlsd_add_test(refine_reference_test SOURCES test_reference.cpp LIBS dlsd_refine dlsd_io LABELS refine)
