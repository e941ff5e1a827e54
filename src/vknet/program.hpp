// The forward pass at one input size as a flat list of steps over numbered tensors, built
// without a device so that memory can be planned (and reported) anywhere.
#pragma once

#include <string>
#include <vector>

#include "dlsd/memory_plan.hpp"
#include "dlsd/net/architecture.hpp"

namespace dlsd::vknet {

// One 3x3 conv of the network (+ ReLU + BN), in execution order.
struct ConvSpec {
  std::string conv, bn;  // state_dict prefixes, e.g. "backbone.block1.0", "backbone.block1.2"
  int cin = 0, cout = 0;
  std::vector<int> in_map;  // packed input channel of each PyTorch input channel
  int cin4 = 0, cout4 = 0;
};
std::vector<ConvSpec> conv_specs(const net::NetConfig& config);

enum class StepKind { Input, Conv, Pool, Upcat, Heads };
struct Step {
  StepKind kind;
  std::vector<int> in;  // tensor ids
  int out = -1;         // tensor id (-1 for Heads: it writes the output buffer)
  int conv = -1;        // index into conv_specs for Conv
  std::string label;
  int level = 0;  // Upcat: the output's pyramid level (0 = input resolution)
};
struct TensorSpec {
  int c4, w, h;
};
struct Program {
  std::vector<TensorSpec> tensors;
  std::vector<Step> steps;
};
Program build_program(const net::NetConfig& config, int width, int height);

// Lifetimes of the program's tensors packed into one arena (offsets aligned to `alignment`), of
// texels of `texel_bytes` (16 = fp32, 8 = fp16 storage).
MemoryPlan plan_arena(const Program& p, uint64_t alignment, uint64_t texel_bytes = 16);

}  // namespace dlsd::vknet
