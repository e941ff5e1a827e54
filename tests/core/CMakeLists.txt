dlsd_add_test(test_core_io SOURCES test_lines_io.cpp test_pfm.cpp test_lines_fuzz.cpp test_image_fuzz.cpp LIBS dlsd_io LABELS core)
