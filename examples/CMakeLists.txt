# The examples build inside this project (against the in-tree DeepLSDVK::dlsd) or on their own
# against an installed package, as CI does (docs/install.md):
#   cmake -S examples -B /tmp/ex -DCMAKE_PREFIX_PATH=<prefix> && cmake --build /tmp/ex
cmake_minimum_required(VERSION 3.25)
project(deeplsd_vk_examples LANGUAGES CXX)
if(NOT TARGET DeepLSDVK::dlsd)
  find_package(DeepLSDVK 0.1 CONFIG REQUIRED)
endif()
foreach(ex detect_lines detect_threads)
  add_executable(example_${ex} ${ex}.cpp)
  target_link_libraries(example_${ex} PRIVATE DeepLSDVK::dlsd)
  if(COMMAND dlsd_enable_warnings)
    dlsd_enable_warnings(example_${ex})
  endif()
endforeach()
