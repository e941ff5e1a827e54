// The CPU inference backend of the DeepLSD network (issue 5): same interface and weights as the
// Vulkan backend, BatchNorm in eval mode (running statistics).
#pragma once

#include <memory>

#include "dlsd/net/model.hpp"

namespace dlsd::cpu {

struct CpuOptions {
  int threads = 0;  // threads for GEMMs and elementwise loops; 0 = all hardware threads
};

// Backend named "cpu". The weights are copied; shapes are checked (throws dlsd::Error(Input)
// naming the tensor). forward() returns DF = r * exp(-df_norm) and AF = pi * sigmoid (facts 1.4).
std::unique_ptr<net::Backend> make_cpu_backend(const net::Weights& weights, const CpuOptions& options = {});

}  // namespace dlsd::cpu
