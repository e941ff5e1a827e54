# bench_cpu: forward and forward+backward timings of the CPU engine (issue 5), with the ratio to
# PyTorch CPU measured in the same run when /usr/bin/python3 has torch.
add_executable(bench_cpu bench_cpu.cpp)
target_link_libraries(bench_cpu PRIVATE dlsd_cpu dlsd_net)
target_compile_definitions(bench_cpu PRIVATE
  DLSD_BENCH_TORCH_SCRIPT="${CMAKE_CURRENT_SOURCE_DIR}/torch_bench.py")
dlsd_enable_warnings(bench_cpu)

# bench_cpu_conv: every 3x3 convolution of the UNet alone, per --winograd-min value (same run).
add_executable(bench_cpu_conv bench_conv.cpp)
target_link_libraries(bench_cpu_conv PRIVATE dlsd_cpu dlsd_net)
dlsd_enable_warnings(bench_cpu_conv)
