dlsd_add_test(test_vknet
  SOURCES test_layers.cpp test_network.cpp test_engines.cpp test_tuning.cpp
  LIBS dlsd_vknet dlsd_net dlsd_cpu nlohmann_json::nlohmann_json
  LABELS vknet)
# Same ICD choice as the runtime tests (tests/runtime/CMakeLists.txt: DLSD_TEST_VK_ICD).
if(DLSD_TEST_VK_ICD)
  set_property(TEST test_vknet APPEND PROPERTY ENVIRONMENT_MODIFICATION "VK_ICD_FILENAMES=set:${DLSD_TEST_VK_ICD}")
endif()
# Sanitizer builds: no layers at all. The loader unloads layers (validation, Mesa's implicit
# device_select) at vkDestroyInstance, after which LeakSanitizer cannot attribute their
# allocations to a library and the suppressions in tests/lsan.supp cannot match.
if(DLSD_SANITIZE MATCHES "address")
  set_property(TEST test_vknet APPEND PROPERTY ENVIRONMENT_MODIFICATION
               "DLSD_VK_VALIDATION=set:0" "VK_LOADER_LAYERS_DISABLE=set:*")
endif()
