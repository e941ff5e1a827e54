# The facade `dlsd`: wires the network backends (Vulkan, CPU), LSD, the DF/AF filter and the
# refinement together. It is the only module that sees both the network and the line code.
add_library(dlsd_lines_from_fields STATIC lines_from_fields.cpp)
target_include_directories(dlsd_lines_from_fields PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_lines_from_fields PUBLIC dlsd_core dlsd_lsd PRIVATE dlsd_fields)
dlsd_enable_warnings(dlsd_lines_from_fields)

# The facade library `dlsd`.
add_library(dlsd STATIC detector.cpp backends.cpp viz.cpp)
target_include_directories(dlsd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd PUBLIC dlsd_core dlsd_net dlsd_lines_from_fields
  PRIVATE dlsd_io dlsd_cpu dlsd_vknet dlsd_refine dlsd_fields opencv_core opencv_imgproc)
target_compile_definitions(dlsd PRIVATE DLSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
dlsd_enable_warnings(dlsd)
