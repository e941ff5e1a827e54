# bench_eval: one-to-one matching time, per-component solve vs one full-matrix Hungarian (the
# reference's way), on the same random scenes in the same run (docs/eval.md). Not a test.
add_executable(bench_eval bench_eval.cpp)
target_link_libraries(bench_eval PRIVATE dlsd_eval)
dlsd_enable_warnings(bench_eval)
# bench_make_manhattan: synthetic Manhattan scenes with exact VPs, York Urban layout (issue 23).
add_executable(bench_make_manhattan make_manhattan.cpp)
target_link_libraries(bench_make_manhattan PRIVATE dlsd_eval)
dlsd_enable_warnings(bench_make_manhattan)
# bench_vp_diag: per-line deviation from the GT VPs and oracle VP fits for LSD, DeepLSD and
# DeepLSD on rasterized GT fields (issue 23's VP diagnosis; README).
if(TARGET dlsd AND TARGET dlsd_gt AND TARGET dlsd_refine)
  add_executable(bench_vp_diag vp_diag.cpp)
  target_link_libraries(bench_vp_diag PRIVATE dlsd dlsd_eval dlsd_gt dlsd_refine dlsd_io)
  dlsd_enable_warnings(bench_vp_diag)
endif()
