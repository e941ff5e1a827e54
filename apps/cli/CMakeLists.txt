# The `deeplsd` executable: main.cpp + one cmd_<name>.cpp per subcommand (self-registering).
file(GLOB DLSD_CLI_COMMANDS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cmd_*.cpp)

# A subcommand is built only when the library it needs exists, so that a module that is not
# (yet) in the tree never breaks the executable.
set(_dlsd_cmd_requires
  detect:dlsd fields:dlsd train:dlsd_train lsd:dlsd_lsd gt:dlsd_gt refine:dlsd_refine vp:dlsd_refine
  eval:dlsd_eval convert_weights:dlsd_net devices:dlsd_runtime bench:dlsd tune:dlsd_vknet)
set(_dlsd_cmds)
foreach(f ${DLSD_CLI_COMMANDS})
  get_filename_component(_name ${f} NAME_WE)
  string(REGEX REPLACE "^cmd_" "" _name ${_name})
  set(_ok ON)
  foreach(pair ${_dlsd_cmd_requires})
    string(REPLACE ":" ";" _kv ${pair})
    list(GET _kv 0 _k)
    list(GET _kv 1 _lib)
    if(_k STREQUAL _name AND NOT TARGET ${_lib})
      set(_ok OFF)
      message(STATUS "deeplsd: subcommand '${_name}' skipped (${_lib} not built)")
    endif()
  endforeach()
  if(_ok)
    list(APPEND _dlsd_cmds ${f})
  endif()
endforeach()

add_executable(deeplsd main.cpp batch.cpp memory_option.cpp output.cpp vulkan_options.cpp ${_dlsd_cmds})
target_compile_definitions(deeplsd PRIVATE DLSD_VERSION="${PROJECT_VERSION}"
  DLSD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(deeplsd PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(deeplsd PRIVATE dlsd_core dlsd_io dlsd_runtime
  opencv_core opencv_imgproc nlohmann_json::nlohmann_json Threads::Threads)
# Every module library that exists is linked.
foreach(lib dlsd_lsd dlsd_refine dlsd_gt dlsd_net dlsd_vknet dlsd_cpu dlsd_eval dlsd_train dlsd)
  if(TARGET ${lib})
    target_link_libraries(deeplsd PRIVATE ${lib})
  endif()
endforeach()
if(TARGET dlsd_vknet)
  target_compile_definitions(deeplsd PRIVATE DLSD_CLI_HAVE_VKNET=1)  # devices --verbose: tuning
endif()
dlsd_enable_warnings(deeplsd)
