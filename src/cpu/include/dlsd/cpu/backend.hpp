// The CPU inference backend of the DeepLSD network (issue 5): same interface and weights as the
// Vulkan backend, BatchNorm in eval mode (running statistics).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "dlsd/net/model.hpp"

namespace dlsd::cpu {

struct CpuOptions {
  int threads = 0;  // threads of every kernel; 0 = all hardware threads
  // Winograd F(4x4, 3x3) for 3x3 convolutions whose batch holds at least this many pixels
  // (N * H * W; 0 = never); smaller ones (few tiles per weight) use the direct kernel. Measured
  // crossover, docs/cpu.md. AVX-512 CPUs only.
  std::size_t winograd_min_pixels = 64 * 64;
  bool force_gemm = false;  // im2col + OpenBLAS sgemm everywhere (the non-AVX-512 path)
};

// Backend named "cpu". The weights are copied; shapes are checked (throws dlsd::Error(Input)
// naming the tensor). forward() returns DF = r * exp(-df_norm) and AF = pi * sigmoid (facts 1.4).
// The memory the CPU engine plans a forward for when the user sets no limit: a 1/kBudgetShare
// share of physical memory, clamped to [kBudgetMin, kBudgetMax]. Larger inputs run as tiles
// (dlsd/net/tiling.hpp); tiles this size cost ~10 % extra compute at 12 MP (docs/cpu.md).
inline constexpr uint64_t kBudgetShare = 32;
inline constexpr uint64_t kBudgetMin = uint64_t(128) << 20, kBudgetMax = uint64_t(512) << 20;
uint64_t default_cpu_budget();

std::unique_ptr<net::Backend> make_cpu_backend(const net::Weights& weights, const CpuOptions& options = {});

}  // namespace dlsd::cpu
