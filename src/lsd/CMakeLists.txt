# dlsd_lsd: Line Segment Detector (classic and external-gradient modes). No Vulkan, no OpenCV.
#
# The per-pixel and per-region code is compiled twice: strict IEEE (namespace detail::generic)
# and, on x86-64, with fused multiply-adds (detail::fma, -mavx2 -mfma -ffp-contract=fast), which is how
# the reference binaries behind ../shared/data/lsd-reference were built; lsd.cpp picks the FMA
# build at run time when the CPU has it (docs/lsd.md "Exactness").
set(_dlsd_lsd_impl gaussian.cpp gradient.cpp region.cpp nfa.cpp core.cpp)

function(_dlsd_lsd_impl_lib name arch)
  add_library(${name} OBJECT ${_dlsd_lsd_impl})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(${name} PRIVATE dlsd_core Threads::Threads)
  target_compile_definitions(${name} PRIVATE DLSD_LSD_ARCH=${arch} DLSD_LSD_ARCH_IS_${arch}=1)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  dlsd_enable_warnings(${name})
endfunction()

_dlsd_lsd_impl_lib(dlsd_lsd_generic generic)
set(_dlsd_lsd_objs $<TARGET_OBJECTS:dlsd_lsd_generic>)
set(_dlsd_lsd_fma 0)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  _dlsd_lsd_impl_lib(dlsd_lsd_fma fma)
  target_compile_options(dlsd_lsd_fma PRIVATE -mavx2 -mfma -ffp-contract=fast)
  list(APPEND _dlsd_lsd_objs $<TARGET_OBJECTS:dlsd_lsd_fma>)
  set(_dlsd_lsd_fma 1)
endif()

add_library(dlsd_lsd STATIC lsd.cpp ${_dlsd_lsd_objs})
target_include_directories(dlsd_lsd PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dlsd_lsd PUBLIC dlsd_core PRIVATE Threads::Threads)
target_compile_definitions(dlsd_lsd PRIVATE DLSD_LSD_HAVE_FMA=${_dlsd_lsd_fma})
dlsd_enable_warnings(dlsd_lsd)
