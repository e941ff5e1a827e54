// Naive CPU reference of every layer of the DeepLSD network and of the whole forward pass
// (../shared/docs/deeplsd-facts.md sections 1.2-1.5). Plain single-threaded loops written for
// clarity; the Vulkan and fast CPU backends are tested against these functions.
#pragma once

#include <chrono>
#include <cstddef>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dlsd/net/model.hpp"

namespace dlsd::net::ref {

// A dense float tensor in NCHW order: element (n, c, y, x) at ((n * c_ + c) * h + y) * w + x.
struct NCHW {
  int n = 0, c = 0, h = 0, w = 0;
  std::vector<float> data;

  NCHW() = default;
  NCHW(int n_, int c_, int h_, int w_, float fill = 0.0f)
      : n(n_), c(c_), h(h_), w(w_), data(size_t(n_) * c_ * h_ * w_, fill) {}
  size_t size() const { return data.size(); }
  size_t index(int in, int ic, int y, int x) const { return ((size_t(in) * c + ic) * h + y) * w + x; }
  float& at(int in, int ic, int y, int x) { return data[index(in, ic, y, x)]; }
  float at(int in, int ic, int y, int x) const { return data[index(in, ic, y, x)]; }
  float* plane(int in, int ic) { return data.data() + index(in, ic, 0, 0); }
  const float* plane(int in, int ic) const { return data.data() + index(in, ic, 0, 0); }
};

// --- layers (each validates its shapes and throws dlsd::Error(Internal) on a mismatch) ---

// 2D convolution, stride 1, zero padding k/2 (k odd), with bias. weight [cout, cin, k, k], bias [cout].
NCHW conv2d(const NCHW& x, const Tensor& weight, const Tensor& bias);
void relu_inplace(NCHW& x);
void sigmoid_inplace(NCHW& x);
// Eval-mode BatchNorm: y = gamma * (x - mean) / sqrt(var + eps) + beta (facts 1.5), per channel.
void batchnorm_inplace(NCHW& x, const Tensor& gamma, const Tensor& beta, const Tensor& mean,
                       const Tensor& var, float eps = 1e-5f);
// conv3x3 + ReLU + BN, the unit of every block. `conv` and `bn` are state_dict prefixes, e.g.
// "backbone.block1.0" and "backbone.block1.2".
NCHW conv3x3_relu_bn(const NCHW& x, const Weights& w, const std::string& conv, const std::string& bn);
// The same with the tensors given directly.
NCHW conv3x3_relu_bn(const NCHW& x, const Tensor& weight, const Tensor& bias, const Tensor& gamma,
                     const Tensor& beta, const Tensor& mean, const Tensor& var);
// AvgPool2d(2, 2): floor(h / 2) x floor(w / 2), no padding.
NCHW avgpool2(const NCHW& x);
// F.interpolate(mode='bilinear', align_corners=False, size=(oh, ow)):
// src = max((dst + 0.5) * in / out - 0.5, 0), neighbours clamped at in - 1 (facts 1.2).
NCHW upsample_bilinear(const NCHW& x, int oh, int ow);
// Channel concatenation [a, b] (same n, h, w).
NCHW concat_channels(const NCHW& a, const NCHW& b);
// cat(upsample_bilinear(dec -> skip size), skip), the decoder input (facts 1.2).
NCHW upsample_concat(const NCHW& dec, const NCHW& skip);
// Output transforms (facts 1.4): DF = r * exp(-x) of the ReLU head output; AF = pi * sigmoid(x) of
// the raw head output (before the Sigmoid). One channel in, one image per batch item out.
Image<float> df_transform(const NCHW& head_relu, float r, int item = 0);
Image<float> af_transform(const NCHW& head_logits, int item = 0);

// --- whole network ---

// A single-channel NCHW tensor holding `image01` (n = 1).
NCHW from_image(ImageView<const float> image01);

// Intermediate outputs of one forward pass, in execution order, named
// by the BlockSpec names of architecture(): "block1".."block4", "deblock4".."deblock1" (block
// outputs), "df_head" (after its ReLU, i.e. df_norm), "angle_head" (logits before the Sigmoid),
// then "df", "af" (1 channel each).
// `times` holds the milliseconds spent since the previous entry (or since the Trace was made),
// per entry; with keep_tensors = false only the times are kept (for Backend::last_timings).
struct Trace {
  bool keep_tensors = true;
  std::vector<std::pair<std::string, NCHW>> layers;
  std::vector<LayerTime> times;
  std::chrono::steady_clock::time_point mark = std::chrono::steady_clock::now();
  const NCHW& get(const std::string& name) const;
};

// Full forward of a batch (x: n x 1 x H x W, H, W >= net::min_input_side): the blocks of
// net::architecture(w.config) in order; returns DF and AF as n x 1 x H x W.
// `where` places x in a larger image for tiled runs (dlsd/net/tiling.hpp); null = x is the image.
std::pair<NCHW, NCHW> forward_nchw(const Weights& w, const NCHW& x, Trace* trace = nullptr,
                                   const TileGeometry* where = nullptr);

}  // namespace dlsd::net::ref

namespace dlsd::net {

// Whole-network reference forward of one grayscale image in [0, 1] (validated: non-empty, finite).
Fields reference_forward(const Weights& w, ImageView<const float> image01);

// The reference as a Backend named "reference" (owns a copy of the weights; validates them).
std::unique_ptr<Backend> make_reference_backend(Weights w);

}  // namespace dlsd::net
