dlsd_add_test(gt_rasterize_test SOURCES test_rasterize.cpp LIBS dlsd_gt LABELS gt)
