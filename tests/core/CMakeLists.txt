dlsd_add_test(test_core_io SOURCES test_lines_io.cpp test_pfm.cpp test_lines_fuzz.cpp test_image_fuzz.cpp LIBS dlsd_io LABELS core)
dlsd_add_test(test_memory_plan SOURCES memory_plan_test.cpp LIBS dlsd_memory LABELS core)
