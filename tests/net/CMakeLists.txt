dlsd_add_test(test_net_weights SOURCES test_weights.cpp LIBS dlsd_net LABELS net)
