dlsd_add_test(gt_rasterize_test SOURCES test_rasterize.cpp LIBS dlsd_gt LABELS gt)
dlsd_add_test(gt_homography_test SOURCES test_homography.cpp LIBS dlsd_gt LABELS gt)
dlsd_add_test(gt_ha_test SOURCES test_ha.cpp LIBS dlsd_gt LABELS gt)
dlsd_add_test(gt_io_test SOURCES test_gt_io.cpp LIBS dlsd_gt LABELS gt)
