# A parent project that embeds DeepLSD-VK with add_subdirectory (configure-only check in
# tests/install/install_check.sh): its build type and options must win, and the target
# DeepLSDVK::dlsd must exist as it does for find_package.
cmake_minimum_required(VERSION 3.25)
project(dlsd_parent LANGUAGES CXX)
set(DLSD_BUILD_TESTS OFF CACHE BOOL "")
set(DLSD_BUILD_BENCH OFF CACHE BOOL "")
set(DLSD_BUILD_PYTHON OFF CACHE BOOL "")
add_subdirectory(${DLSD_SOURCE} deeplsd)
if(NOT TARGET DeepLSDVK::dlsd)
  message(FATAL_ERROR "DeepLSDVK::dlsd missing after add_subdirectory")
endif()
add_executable(parent_app ${DLSD_SOURCE}/examples/detect_lines.cpp)
target_link_libraries(parent_app PRIVATE DeepLSDVK::dlsd)
