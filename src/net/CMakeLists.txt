# dlsd_net: the network contract (model.hpp), its architecture and weight files, the naive CPU
# reference forward and the PyTorch checkpoint converter. No Vulkan.
add_library(dlsd_net STATIC
  architecture.cpp
  backend.cpp
  pickle.cpp
  torch_checkpoint.cpp
  zip_reader.cpp
  reference.cpp
  tiling.cpp
  weights_io.cpp)
target_include_directories(dlsd_net PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_net PUBLIC dlsd_core)
# random_weights must give bit-identical values to tools/make_net_fixtures.py: no FMA contraction.
set_source_files_properties(architecture.cpp PROPERTIES COMPILE_OPTIONS -ffp-contract=off)
dlsd_enable_warnings(dlsd_net)
