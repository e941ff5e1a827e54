#include "pack.hpp"

#include <cmath>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"

namespace dlsd::vknet {

std::vector<int> identity_map(int channels) {
  std::vector<int> m(static_cast<size_t>(channels));
  for (int c = 0; c < channels; ++c) m[static_cast<size_t>(c)] = c;
  return m;
}

std::vector<int> concat_map(int c_up, int c_skip) {
  std::vector<int> m = identity_map(c_up);
  for (int c = 0; c < c_skip; ++c) m.push_back(c4_of(c_up) * 4 + c);
  return m;
}

std::vector<float> pack_conv3x3(const net::Tensor& weight, const std::vector<int>& in_map, int cin4) {
  if (weight.shape.size() != 4 || weight.shape[2] != 3 || weight.shape[3] != 3 ||
      weight.shape[1] != static_cast<int64_t>(in_map.size()))
    fail(ErrorKind::Internal, "pack_conv3x3: unexpected shape of " + weight.name);
  const int cout = static_cast<int>(weight.shape[0]), cin = static_cast<int>(weight.shape[1]);
  const int blocks = (cout + 7) / 8;
  std::vector<float> out(static_cast<size_t>(blocks) * cin4 * 72 * 4, 0.0f);
  for (int co = 0; co < cout; ++co)
    for (int ci = 0; ci < cin; ++ci) {
      const int cp = in_map[static_cast<size_t>(ci)];
      const int cb = co / 8, half = (co % 8) / 4, q = co % 4, ci4 = cp / 4, j = cp % 4;
      for (int t = 0; t < 9; ++t) {
        const size_t texel = ((static_cast<size_t>(cb) * cin4 + ci4) * 9 + t) * 8 + half * 4 + j;
        out[texel * 4 + q] = weight.data[(static_cast<size_t>(co) * cin + ci) * 9 + t];
      }
    }
  return out;
}

std::vector<float> pack_epilogue(const net::Tensor& bias, const BnParams* bn, int cout) {
  const int planes = (cout + 7) / 8 * 2;
  std::vector<float> out(static_cast<size_t>(planes) * 12, 0.0f);
  for (int co = 0; co < cout; ++co) {
    const size_t base = static_cast<size_t>(co / 4) * 12 + co % 4;
    float scale = 1.0f, shift = 0.0f;
    if (bn) {
      // Eval BatchNorm as an affine map (facts 1.5): scale = gamma / sqrt(var + eps).
      scale = bn->gamma->data[co] / std::sqrt(bn->var->data[co] + net::kBnEps);
      shift = bn->beta->data[co] - bn->mean->data[co] * scale;
    }
    out[base] = bias.data[co];
    out[base + 4] = scale;
    out[base + 8] = shift;
  }
  return out;
}

std::vector<float> pack_heads(const net::Tensor& df_w, const net::Tensor& df_b, const net::Tensor& af_w,
                              const net::Tensor& af_b) {
  const int c = static_cast<int>(df_w.numel()), c4 = c4_of(c);
  if (af_w.numel() != c) fail(ErrorKind::Internal, "pack_heads: head widths differ");
  std::vector<float> out(static_cast<size_t>(2 * c4 + 1) * 4, 0.0f);
  for (int i = 0; i < c; ++i) {
    out[static_cast<size_t>(i)] = df_w.data[i];
    out[static_cast<size_t>(c4 * 4 + i)] = af_w.data[i];
  }
  out[static_cast<size_t>(8 * c4)] = df_b.data[0];
  out[static_cast<size_t>(8 * c4 + 1)] = af_b.data[0];
  return out;
}

std::vector<float> pack_activation(const net::ref::NCHW& x, const std::vector<int>& in_map, int c4) {
  const size_t pw = static_cast<size_t>(x.w) + 2, plane = pw * static_cast<size_t>(x.h + 2);
  std::vector<float> out(tensor_bytes(c4, x.w, x.h) / 4, 0.0f);
  for (int c = 0; c < x.c; ++c) {
    const int cp = in_map[static_cast<size_t>(c)];
    for (int y = 0; y < x.h; ++y)
      for (int xx = 0; xx < x.w; ++xx) {
        const size_t texel = kSlackTexels + static_cast<size_t>(cp / 4) * plane + (y + 1) * pw + xx + 1;
        out[texel * 4 + cp % 4] = x.at(0, c, y, xx);
      }
  }
  return out;
}

net::ref::NCHW unpack_activation(const std::vector<float>& texels, int channels, int w, int h) {
  net::ref::NCHW x(1, channels, h, w);
  const size_t pw = static_cast<size_t>(w) + 2, plane = pw * static_cast<size_t>(h + 2);
  for (int c = 0; c < channels; ++c)
    for (int y = 0; y < h; ++y)
      for (int xx = 0; xx < w; ++xx) {
        const size_t texel = kSlackTexels + static_cast<size_t>(c / 4) * plane + (y + 1) * pw + xx + 1;
        x.at(0, c, y, xx) = texels[texel * 4 + c % 4];
      }
  return x;
}

}  // namespace dlsd::vknet
