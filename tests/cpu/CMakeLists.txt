dlsd_add_test(test_cpu_kernels SOURCES test_kernels.cpp LIBS dlsd_cpu LABELS cpu)
dlsd_add_test(test_cpu_train SOURCES test_train.cpp fixture_file.cpp LIBS dlsd_cpu LABELS cpu)
