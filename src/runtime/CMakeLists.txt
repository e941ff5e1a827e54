# dlsd_runtime: the Vulkan compute runtime (instance, devices, buffers, kernels, command
# lists). Knows nothing of networks or lines (docs/runtime.md).
add_library(dlsd_runtime STATIC
  buffer.cpp command.cpp context.cpp device.cpp kernel.cpp vk_check.cpp)
target_include_directories(dlsd_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_runtime PUBLIC dlsd_core dlsd_memory Vulkan::Vulkan)
dlsd_enable_warnings(dlsd_runtime)
