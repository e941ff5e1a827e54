# bench_vknet: forward timings of the Vulkan UNet (issue 4); --torch measures PyTorch CPU
# (2 threads) in the same run through torch_unet.py.
if(TARGET dlsd_vknet)
  add_executable(bench_vknet bench_vknet.cpp)
  target_link_libraries(bench_vknet PRIVATE dlsd_vknet dlsd_net)
  target_compile_definitions(bench_vknet PRIVATE DLSD_BENCH_TORCH_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/torch_unet.py")
  dlsd_enable_warnings(bench_vknet)
endif()
