// Single UNet layers on a Vulkan device, with host tensors in and out: what the per-layer
// tests compare with the naive CPU reference (dlsd/net/reference.hpp). The network itself
// (backend.hpp) records the same dispatches without host round trips.
#pragma once

#include <cstdint>
#include <memory>
#include <utility>

#include "dlsd/image.hpp"
#include "dlsd/net/reference.hpp"
#include "dlsd/runtime/context.hpp"

namespace dlsd::vknet {

// Eval BatchNorm parameters (facts 1.5).
struct BnParams {
  const net::Tensor *gamma, *beta, *mean, *var;
};

class LayerRunner {
 public:
  explicit LayerRunner(const rt::Context& ctx);
  ~LayerRunner();
  LayerRunner(const LayerRunner&) = delete;
  LayerRunner& operator=(const LayerRunner&) = delete;

  // Shader variant of conv3x3(): -1 = the one the network uses for the shape, 0..conv_variants()-1
  // a specific one (src/vknet/ops.hpp ConvVariant), for tests and benchmarks.
  void set_conv_variant(int variant);
  static int conv_variants();
  static const char* conv_variant_name(int variant);
  // Outputs larger than `bytes` (at most the device's maxStorageBufferRange) are written
  // through storage texel buffers instead of storage buffers: tests of that fallback path.
  void set_storage_limit(uint64_t bytes);
  // GPU time (timestamps) of the last layer's dispatch in ms, 0 without timestamps.
  double last_ms() const;

  // 3x3 conv (stride 1, zero pad 1, bias), then ReLU + BN when `bn` is given. x: 1 x cin x h x w.
  net::ref::NCHW conv3x3(const net::ref::NCHW& x, const net::Tensor& weight, const net::Tensor& bias,
                         const BnParams* bn);
  net::ref::NCHW avgpool2(const net::ref::NCHW& x);
  // cat([bilinear_up(dec -> skip size), skip]).
  net::ref::NCHW upsample_concat(const net::ref::NCHW& dec, const net::ref::NCHW& skip);
  // The two 1x1 heads and the output transforms: (DF = r exp(-relu), AF = pi sigmoid).
  std::pair<Image<float>, Image<float>> heads(const net::ref::NCHW& df_feat, const net::ref::NCHW& af_feat,
                                              const net::Tensor& df_w, const net::Tensor& df_b,
                                              const net::Tensor& af_w, const net::Tensor& af_b, float r);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dlsd::vknet
