# Fault behaviour of issue 11 (docs/reliability.md).
if(TARGET dlsd_vknet)
  dlsd_add_test(test_vulkan_faults SOURCES test_vulkan_faults.cpp LIBS dlsd_vknet dlsd_net LABELS faults vknet)
  # Same ICD and sanitizer settings as test_vknet (tests/vknet/CMakeLists.txt).
  if(DLSD_TEST_VK_ICD)
    set_property(TEST test_vulkan_faults APPEND PROPERTY ENVIRONMENT_MODIFICATION
                 "VK_ICD_FILENAMES=set:${DLSD_TEST_VK_ICD}")
  endif()
  if(DLSD_SANITIZE MATCHES "address")
    set_property(TEST test_vulkan_faults APPEND PROPERTY ENVIRONMENT_MODIFICATION
                 "DLSD_VK_VALIDATION=set:0" "VK_LOADER_LAYERS_DISABLE=set:*")
  endif()
endif()
# CLI faults: unwritable outputs, interrupted and resumed batches, no Vulkan driver, a huge input.
if(TARGET deeplsd AND EXISTS ${PROJECT_SOURCE_DIR}/models/deeplsd.dlsd)
  add_test(NAME faults_cli_test COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults_cli_test.sh
    $<TARGET_FILE:deeplsd> ${PROJECT_SOURCE_DIR})
  set_tests_properties(faults_cli_test PROPERTIES LABELS "faults;cli" TIMEOUT 600)
  if(DLSD_SANITIZE MATCHES "address")
    set_property(TEST faults_cli_test APPEND PROPERTY ENVIRONMENT_MODIFICATION "VK_LOADER_LAYERS_DISABLE=set:*")
  endif()
endif()
