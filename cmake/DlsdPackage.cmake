# Packaging (docs/install.md): the bundled model in the build tree, the shared facade library
# libdeeplsd-vk (target DeepLSDVK::dlsd), install rules, the CMake package DeepLSDVK and the
# pkg-config file deeplsd-vk.pc.

# The model where default_model_path() looks for it from the build tree (<dir of build/deeplsd>/share).
set(DLSD_MODEL_FILE ${PROJECT_SOURCE_DIR}/models/deeplsd.dlsd)
set(DLSD_MODEL_SUBDIR share/deeplsd-vk)
if(EXISTS ${DLSD_MODEL_FILE})
  configure_file(${DLSD_MODEL_FILE} ${PROJECT_BINARY_DIR}/${DLSD_MODEL_SUBDIR}/deeplsd.dlsd COPYONLY)
endif()

# The facade's public headers: no engine, Vulkan, OpenCV or Ceres types in them.
set(DLSD_PUBLIC_HEADERS
  include/dlsd/error.hpp include/dlsd/fields.hpp include/dlsd/image.hpp include/dlsd/log.hpp include/dlsd/segment.hpp
  include/dlsd/timeline.hpp
  src/detector/include/dlsd/detector/detector.hpp src/detector/include/dlsd/detector/line_options.hpp
  src/core/include/dlsd/io/image_io.hpp)

if(DLSD_BUILD_SHARED AND TARGET dlsd)
  # One shared library holding the facade, image reading and every engine they use (the module
  # libraries are static and position-independent); its own dependencies (OpenCV, Ceres,
  # Vulkan, OpenBLAS) are private, so a consumer needs none of their headers or CMake packages.
  file(WRITE ${PROJECT_BINARY_DIR}/dlsd_shared.cpp "// libdeeplsd-vk: the objects come from the static module libraries.\n")
  add_library(dlsd_shared SHARED ${PROJECT_BINARY_DIR}/dlsd_shared.cpp)
  target_link_libraries(dlsd_shared PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,dlsd,dlsd_io>")
  # dlsd itself links dlsd_io (image writing for the pictures); the whole archive wins there too.
  set_target_properties(dlsd_shared PROPERTIES LINK_LIBRARY_OVERRIDE_dlsd_io WHOLE_ARCHIVE)
  target_include_directories(dlsd_shared INTERFACE
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src/detector/include>
    $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src/core/include>
    $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(dlsd_shared INTERFACE cxx_std_20)
  set_target_properties(dlsd_shared PROPERTIES OUTPUT_NAME deeplsd-vk EXPORT_NAME dlsd
    VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
    LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
  add_library(DeepLSDVK::dlsd ALIAS dlsd_shared)  # the same name for add_subdirectory users
endif()

if(NOT DLSD_INSTALL)
  return()
endif()

include(CMakePackageConfigHelpers)
set(DLSD_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/DeepLSDVK CACHE STRING
    "Where DeepLSDVKConfig.cmake is installed (relative to the prefix)")
set(DLSD_INSTALL_MODELDIR ${CMAKE_INSTALL_DATADIR}/deeplsd-vk CACHE STRING
    "Where the bundled model is installed; must stay ../share/deeplsd-vk from bin/ and lib/")

if(TARGET deeplsd)
  install(TARGETS deeplsd RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
if(EXISTS ${DLSD_MODEL_FILE})
  install(FILES ${DLSD_MODEL_FILE} DESTINATION ${DLSD_INSTALL_MODELDIR})
endif()
foreach(h ${DLSD_PUBLIC_HEADERS})
  string(REGEX REPLACE "^(.*/)?include/" "" _rel ${h})  # dlsd/... below the include folder
  get_filename_component(_dir ${_rel} DIRECTORY)
  install(FILES ${PROJECT_SOURCE_DIR}/${h} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/${_dir})
endforeach()

if(TARGET dlsd_shared)
  install(TARGETS dlsd_shared EXPORT DeepLSDVKTargets
    LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(EXPORT DeepLSDVKTargets NAMESPACE DeepLSDVK:: DESTINATION ${DLSD_INSTALL_CMAKEDIR})
  file(WRITE ${PROJECT_BINARY_DIR}/DeepLSDVKConfig.cmake
    "# DeepLSDVK: find_package(DeepLSDVK CONFIG) -> imported target DeepLSDVK::dlsd (docs/install.md).\n"
    "include(\"\${CMAKE_CURRENT_LIST_DIR}/DeepLSDVKTargets.cmake\")\n")
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/DeepLSDVKConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)  # 0.x: minor versions may break
  install(FILES ${PROJECT_BINARY_DIR}/DeepLSDVKConfig.cmake ${PROJECT_BINARY_DIR}/DeepLSDVKConfigVersion.cmake
    DESTINATION ${DLSD_INSTALL_CMAKEDIR})

  # pkg-config: relocatable (prefix from ${pcfiledir}), since `cmake --install --prefix P`
  # chooses the prefix after configuration.
  set(_pcdir ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
  file(RELATIVE_PATH DLSD_PC_TO_PREFIX /root/${_pcdir} /root)
  configure_file(${PROJECT_SOURCE_DIR}/cmake/deeplsd-vk.pc.in ${PROJECT_BINARY_DIR}/deeplsd-vk.pc @ONLY)
  install(FILES ${PROJECT_BINARY_DIR}/deeplsd-vk.pc DESTINATION ${_pcdir})
endif()
