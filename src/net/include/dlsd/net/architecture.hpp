// The layer list of DeepLSD's VGG-UNet + DF/AF heads (../shared/docs/deeplsd-facts.md sections 1.2,
// 1.3 and 2), for any encoder widths, and the state_dict it implies.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dlsd/net/model.hpp"

namespace dlsd::net {

// Inner width of both heads, independent of the encoder widths (facts 1.3).
inline constexpr int kHeadWidth = 64;
// BatchNorm epsilon (PyTorch default, facts 1.5).
inline constexpr float kBnEps = 1e-5f;

enum class BlockKind { Encoder, Decoder, Head };

// One Sequential of the network: conv3x3 .0 (cin -> cmid), ReLU .1, BN .2, conv3x3 .3 (cmid -> cout),
// ReLU .4, BN .5; heads add conv1x1 .6 (cout -> 1) and the final ReLU (DF) or Sigmoid (AF) .7.
// Encoder blocks 2-4 read avgpool(previous block); decoder blocks 3-1 read
// cat(bilinear_up(previous decoder block -> skip size), skip) with skip = encoder block of that number.
struct BlockSpec {
  std::string prefix;  // state_dict prefix, e.g. "backbone.block1", "df_head"
  BlockKind kind = BlockKind::Encoder;
  int cin = 0;
  int cmid = 0;
  int cout = 0;
};

// The 10 blocks in state_dict order: block1..block4, deblock4..deblock1, df_head, angle_head.
std::vector<BlockSpec> architecture(const NetConfig& config);

// One state_dict entry (name and PyTorch shape).
struct TensorSpec {
  std::string name;
  std::vector<int64_t> shape;
  int64_t numel() const {
    int64_t n = 1;
    for (auto s : shape) n *= s;
    return n;
  }
};

// The state_dict entries in PyTorch order (facts 2): per block X: X.0.weight, X.0.bias, X.2.weight,
// X.2.bias, X.2.running_mean, X.2.running_var, [X.2.num_batches_tracked], X.3.*, X.5.*, heads X.6.*.
// Without num_batches_tracked (the default, as stored in Weights): 124 entries; with: 144.
std::vector<TensorSpec> expected_tensors(const NetConfig& config, bool with_num_batches_tracked = false);

// Number of trainable parameters (conv weights + biases + BN gamma/beta); full = 8,563,330,
// tiny = 2,217,730 (facts 1.7). Running statistics are not counted.
int64_t parameter_count(const NetConfig& config);

// Throws dlsd::Error(Usage) unless every width is in [1, 4096] and r is finite and > 0.
void validate_config(const NetConfig& config);

// Reads the widths from the shapes of the conv .0 weights of block1..block4 (any widths, not only
// full and tiny). r is not stored in a state_dict: it is set to 5 (facts 1.4). Throws
// dlsd::Error(Input) naming the missing or malformed tensor.
NetConfig detect_config(const std::vector<Tensor>& tensors);

// Checks that `w.tensors` are exactly expected_tensors(w.config) (names, order, shapes, data sizes),
// that every value is finite and that every running_var is >= 0. Throws dlsd::Error(Input) whose
// message starts with `source` (a file name or "weights") and names the first bad tensor.
void validate_weights(const Weights& w, const std::string& source = "weights");

// Puts tensors given in any order into state_dict order (matching by name) and validates them;
// an absent, duplicate or unexpected name is a dlsd::Error(Input).
Weights make_weights(const NetConfig& config, std::vector<Tensor> tensors, const std::string& source);

// Random weights from a seed, reproducible across platforms and in tools/make_net_fixtures.py.
// Element k (counting from 1 over all tensors in state_dict order) takes u_k = top 24 bits of the
// k-th output of splitmix64(seed) / 2^24, and the value lo + (hi - lo) * u_k in double, rounded to float.
enum class InitKind {
  // PyTorch's defaults: conv weight and bias U(-1/sqrt(fan_in), 1/sqrt(fan_in)) (kaiming_uniform_
  // with a = sqrt(5)); BN gamma 1, beta 0, running_mean 0, running_var 1.
  PyTorch,
  // For test fixtures, keeps activations O(1) through the 20 layers: conv weight
  // U(+-sqrt(6/fan_in)) (He), bias U(-0.1, 0.1) (heads' 1x1 bias U(0.5, 1.5)), BN gamma U(0.5, 1.5), beta
  // U(-0.5, 0.5),
  // running_mean U(0, 0.5), running_var U(0.5, 2).
  Fixture,
};
Weights random_weights(const NetConfig& config, uint64_t seed, InitKind kind = InitKind::PyTorch);

}  // namespace dlsd::net
