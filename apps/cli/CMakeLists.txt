# The `deeplsd` executable: main.cpp + one cmd_<name>.cpp per subcommand (self-registering).
file(GLOB DLSD_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)
add_executable(deeplsd main.cpp batch.cpp ${DLSD_CLI_COMMANDS})
target_compile_definitions(deeplsd PRIVATE DLSD_VERSION="${PROJECT_VERSION}"
  DLSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(deeplsd PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(deeplsd PRIVATE dlsd_core dlsd_io dlsd_runtime)
# Modules link here once they exist (each helper adds its library to this list).
foreach(lib dlsd_lsd dlsd_refine dlsd_gt dlsd_net dlsd_vknet dlsd_cpu dlsd_eval dlsd_train dlsd)
  if(TARGET ${lib})
    target_link_libraries(deeplsd PRIVATE ${lib})
  endif()
endforeach()
dlsd_enable_warnings(deeplsd)
