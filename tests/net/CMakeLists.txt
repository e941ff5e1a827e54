dlsd_add_test(test_net_weights SOURCES test_weights.cpp LIBS dlsd_net LABELS net)
dlsd_add_test(test_net_reference SOURCES test_reference.cpp LIBS dlsd_net nlohmann_json::nlohmann_json LABELS net)
