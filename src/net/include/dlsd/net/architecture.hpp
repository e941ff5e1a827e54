// The layer list of DeepLSD's VGG-UNet + DF/AF heads (../shared/docs/deeplsd-facts.md sections 1.2,
// 1.3 and 2), for any encoder widths, and the state_dict it implies.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dlsd/net/model.hpp"

namespace dlsd::net {

// Inner width of both heads in DeepLSD, independent of the encoder widths (facts 1.3); the
// default of NetConfig::head_width.
inline constexpr int kHeadWidth = 64;
// BatchNorm epsilon (PyTorch default, facts 1.5).
inline constexpr float kBnEps = 1e-5f;

enum class BlockKind { Encoder, Decoder, Head };

// What a block reads (facts 1.2): the network input, avgpool2 of an earlier block's output, an
// earlier block's output as it is, or cat([bilinear_up(earlier block -> skip size), skip]).
enum class BlockInput { Image, Pool, Direct, UpCat };

// What a head's last activation makes of its 1x1 conv (facts 1.3, 1.4): the DF (ReLU, then
// r exp(-x)) or the AF (pi sigmoid(x)).
enum class HeadOutput { None, DistanceField, AngleField };

// One Sequential of the network: conv3x3 .0 (cin -> cmid), ReLU .1, BN .2, conv3x3 .3 (cmid -> cout),
// ReLU .4, BN .5; heads add conv1x1 .6 (cout -> 1) and the final ReLU (DF) or Sigmoid (AF) .7.
// The list is the whole network: every engine (net/reference.cpp, cpu/network.cpp + inference.cpp,
// vknet/program.cpp) runs the blocks in list order, wiring each one's input as it says, so a
// change of the architecture is an edit of architecture() alone.
struct BlockSpec {
  std::string prefix;  // state_dict prefix, e.g. "backbone.block1", "df_head"
  std::string name;    // label of timings and traces, e.g. "block1", "deblock3", "df_head"
  BlockKind kind = BlockKind::Encoder;
  int cin = 0;
  int cmid = 0;
  int cout = 0;
  int level = 0;  // pyramid level of its tensors: the input's size floor-halved `level` times
  BlockInput input = BlockInput::Image;
  int from = -1;  // the block (index in the list) whose output it reads; -1 for Image
  int skip = -1;  // UpCat: the block concatenated after the upsampled `from`, at the skip's size
  HeadOutput output = HeadOutput::None;
};

// The blocks in state_dict order, which is also an execution order: block1..blockD (D = depth =
// widths.size()), deblockD..deblock1, df_head, angle_head; 10 blocks for DeepLSD's depth 4.
std::vector<BlockSpec> architecture(const NetConfig& config);

// Pooling steps of the encoder (depth - 1) and the smallest input side they leave non-empty
// (2^pools; 8 for DeepLSD: floor-pools below it leave an empty tensor, as in PyTorch).
int pool_count(const NetConfig& config);
int min_input_side(const NetConfig& config);
// Throws dlsd::Error(Input) when a w x h input is smaller than min_input_side (any engine).
void check_input_size(const NetConfig& config, int w, int h);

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

// Throws dlsd::Error(Usage) unless there are 2 to 8 widths, each in [1, 4096], head_width is in
// [1, 4096] and r is finite and > 0.
void validate_config(const NetConfig& config);

// Reads the widths from the shapes of the conv .0 weights of block1, block2, ... (any widths and
// depth, not only full and tiny), and the head width from df_head.0.weight (64 when absent). r is not stored
// in a state_dict: it is set to 5 (facts 1.4). Throws dlsd::Error(Input) naming the missing or malformed
// tensor.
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
