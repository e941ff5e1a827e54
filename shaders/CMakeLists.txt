# Every .comp in a sub-folder of shaders/ is compiled to SPIR-V and embedded in a library
# named dlsd_shaders_<folder> (e.g. shaders/test -> dlsd_shaders_test, shaders/net ->
# dlsd_shaders_net). Shared includes live in shaders/common.
file(GLOB _dlsd_shader_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(d ${_dlsd_shader_dirs})
  get_filename_component(name ${d} NAME)
  if(IS_DIRECTORY ${d} AND NOT name STREQUAL "common")
    file(GLOB _srcs CONFIGURE_DEPENDS ${d}/*.comp)
    if(_srcs)
      dlsd_add_shaders(dlsd_shaders_${name} SOURCES ${_srcs}
                       INCLUDE_DIRS ${CMAKE_CURRENT_SOURCE_DIR}/common)
    endif()
  endif()
endforeach()
