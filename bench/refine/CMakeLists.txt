# bench_refine: refinement time for ~500 segments with and without VPs (issue 9, docs/refine.md).
# bench_vp_york: VP accuracy on ../shared/data/yorkurban-val (GT segments and LSD).
if(TARGET dlsd_refine AND TARGET dlsd_gt)
  add_executable(bench_refine bench_refine.cpp)
  target_compile_definitions(bench_refine PRIVATE DLSD_BENCH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
  target_link_libraries(bench_refine PRIVATE dlsd_refine dlsd_gt dlsd_io)
  dlsd_enable_warnings(bench_refine)
endif()
add_executable(bench_vp_york bench_vp_york.cpp)
target_compile_definitions(bench_vp_york PRIVATE DLSD_BENCH_SHARED_DATA="${PROJECT_SOURCE_DIR}/../shared/data")
target_link_libraries(bench_vp_york PRIVATE dlsd_refine dlsd_eval dlsd_lsd dlsd_io)
dlsd_enable_warnings(bench_vp_york)
