dlsd_add_test(test_runtime
  SOURCES devices_test.cpp kernel_test.cpp command_test.cpp
  LIBS dlsd_runtime dlsd_shaders_runtime_tests
  LABELS runtime)

# Run on Mesa's lavapipe by default (CI has no GPU); -DDLSD_TEST_VK_ICD= (empty) keeps the
# loader's own choice, e.g. to test on a real GPU.
set(DLSD_TEST_VK_ICD "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json" CACHE STRING
    "Vulkan ICD manifest the Vulkan tests run on (empty: the loader's default)")
if(DLSD_TEST_VK_ICD)
  set_property(TEST test_runtime APPEND PROPERTY ENVIRONMENT_MODIFICATION
               "VK_ICD_FILENAMES=set:${DLSD_TEST_VK_ICD}")
endif()
# Sanitizer builds: no layers at all. The loader unloads layers (validation, Mesa's implicit
# device_select) at vkDestroyInstance, after which LeakSanitizer cannot attribute their
# allocations to a library and the suppressions in tests/lsan.supp cannot match.
if(DLSD_SANITIZE MATCHES "address")
  set_property(TEST test_runtime APPEND PROPERTY ENVIRONMENT_MODIFICATION
               "DLSD_VK_VALIDATION=set:0" "VK_LOADER_LAYERS_DISABLE=set:*")
endif()
