// Host-side packing between PyTorch layouts and the shaders' layouts (docs/vknet.md).
#pragma once

#include <cstdint>
#include <vector>

#include "dlsd/net/model.hpp"
#include "dlsd/net/reference.hpp"
#include "dlsd/vknet/layers.hpp"

namespace dlsd::vknet {

inline constexpr int kSlackTexels = 16;  // before and after every activation tensor

inline int c4_of(int channels) {
  return (channels + 3) / 4;
}
// Bytes of an activation tensor with `c4` planes at w x h (padded planes + slack) of texels of
// `texel_bytes` (16: RGBA32F, 8: RGBA16F).
inline uint64_t tensor_bytes(int c4, int w, int h, uint64_t texel_bytes = 16) {
  return (static_cast<uint64_t>(c4) * static_cast<uint64_t>(w + 2) * static_cast<uint64_t>(h + 2) +
          2 * kSlackTexels) *
         texel_bytes;
}

// Packed position (texel plane * 4 + component) of each input channel of a conv. For a plain
// tensor it is the identity; after cat([up, skip]) with `c_up` channels the skip channels start
// at plane c4_of(c_up).
std::vector<int> identity_map(int channels);
std::vector<int> concat_map(int c_up, int c_skip);

// conv3x3 weight [cout, cin, 3, 3] -> texels [cblock][ci4][tap][half][j] (vec4 over 4 output
// channels), zero for padded channels. `in_map[ci]` = packed input channel.
std::vector<float> pack_conv3x3(const net::Tensor& weight, const std::vector<int>& in_map, int cin4);
// [co4][bias, scale, shift] over ceil(cout/8)*2 planes; with bn == nullptr scale 1, shift 0.
std::vector<float> pack_epilogue(const net::Tensor& bias, const BnParams* bn, int cout);
// The two 1x1 heads: [head][c4] vec4 weights then (df bias, af bias, 0, 0).
std::vector<float> pack_heads(const net::Tensor& df_w, const net::Tensor& df_b, const net::Tensor& af_w,
                              const net::Tensor& af_b);

// NCHW (n = 1) <-> padded texel tensor (including the slack, zero border).
std::vector<float> pack_activation(const net::ref::NCHW& x, const std::vector<int>& in_map, int c4);
net::ref::NCHW unpack_activation(const std::vector<float>& texels, int channels, int w, int h);

}  // namespace dlsd::vknet
