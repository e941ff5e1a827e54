dlsd_add_test(test_cpu_kernels SOURCES test_kernels.cpp LIBS dlsd_cpu LABELS cpu)
dlsd_add_test(test_cpu_train SOURCES test_train.cpp fixture_file.cpp LIBS dlsd_cpu LABELS cpu)
dlsd_add_test(test_cpu_net_fixtures SOURCES test_net_fixtures.cpp
  LIBS dlsd_cpu dlsd_net nlohmann_json::nlohmann_json LABELS cpu)
dlsd_add_test(test_cpu_tiling SOURCES test_tiling.cpp LIBS dlsd_cpu dlsd_net dlsd_io LABELS cpu net)
