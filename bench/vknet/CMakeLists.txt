# bench_vknet: forward timings of the Vulkan UNet (issue 4); --torch measures PyTorch CPU
# (2 threads) in the same run through torch_unet.py.
if(TARGET dlsd_vknet)
  add_executable(bench_vknet bench_vknet.cpp)
  target_link_libraries(bench_vknet PRIVATE dlsd_vknet dlsd_net)
  target_compile_definitions(bench_vknet PRIVATE DLSD_BENCH_TORCH_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/torch_unet.py")
  dlsd_enable_warnings(bench_vknet)
endif()
# bench/gpu_check.sh as a dry run (tiny sizes, test subsets) on the test ICD, so the GPU check
# cannot rot: it needs the CLI and the test binaries as well.
if(TARGET bench_vknet AND TARGET deeplsd AND TARGET test_vknet AND TARGET test_detector AND TARGET test_runtime)
  add_test(NAME gpu_check_dry_run COMMAND bash ${PROJECT_SOURCE_DIR}/bench/gpu_check.sh --dry-run ${CMAKE_BINARY_DIR})
  set_tests_properties(gpu_check_dry_run PROPERTIES LABELS "vknet;bench" TIMEOUT 600)
  if(DLSD_TEST_VK_ICD)
    set_property(TEST gpu_check_dry_run APPEND PROPERTY ENVIRONMENT_MODIFICATION "VK_ICD_FILENAMES=set:${DLSD_TEST_VK_ICD}")
  endif()
endif()
