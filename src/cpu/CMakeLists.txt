# dlsd_cpu: the CPU engine of the DeepLSD network (issue 5): layer kernels (im2col + OpenBLAS
# sgemm), the inference backend "cpu", backward passes, the training loss and Adam.
find_package(PkgConfig REQUIRED)
pkg_check_modules(DLSD_OPENBLAS REQUIRED IMPORTED_TARGET openblas)

add_library(dlsd_cpu STATIC
  conv.cpp
  conv_direct.cpp
  conv_winograd.cpp
  elementwise.cpp
  network.cpp
  inference.cpp
  host_arena.cpp
  backend.cpp
  loss.cpp
  trainer.cpp)
target_include_directories(dlsd_cpu PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_cpu PUBLIC dlsd_net)
target_link_libraries(dlsd_cpu PRIVATE dlsd_memory PkgConfig::DLSD_OPENBLAS Threads::Threads)
dlsd_enable_warnings(dlsd_cpu)
