# dlsd_vknet: the DeepLSD UNet as GLSL compute shaders (shaders/unet) on dlsd_runtime, exposed
# as a dlsd::net::Backend (docs/vknet.md).
add_library(dlsd_vknet STATIC network.cpp ops.cpp pack.cpp program.cpp layers.cpp tuning.cpp)
target_include_directories(dlsd_vknet PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                           PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dlsd_vknet PUBLIC dlsd_net dlsd_runtime PRIVATE dlsd_shaders_unet)
dlsd_enable_warnings(dlsd_vknet)
