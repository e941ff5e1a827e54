dlsd_add_test(test_cpu_kernels SOURCES test_kernels.cpp LIBS dlsd_cpu LABELS cpu)
dlsd_add_test(test_cpu_train SOURCES test_train.cpp fixture_file.cpp LIBS dlsd_cpu LABELS cpu)
if(TARGET dlsd_net)
  dlsd_add_test(test_cpu_net_fixtures SOURCES test_net_fixtures.cpp
    LIBS dlsd_cpu dlsd_net nlohmann_json::nlohmann_json LABELS cpu)
endif()
# The F(6x6, 3x3) kernel is internal (src/cpu/conv_winograd63.hpp): the test includes it directly.
dlsd_add_test(test_cpu_winograd63 SOURCES test_winograd63.cpp LIBS dlsd_cpu LABELS cpu)
target_include_directories(test_cpu_winograd63 PRIVATE ${PROJECT_SOURCE_DIR}/src/cpu)
if(TARGET dlsd_net)
  dlsd_add_test(test_cpu_tiling SOURCES test_tiling.cpp LIBS dlsd_cpu dlsd_net dlsd_io LABELS cpu net)
endif()
