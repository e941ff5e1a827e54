// Single UNet layers on a Vulkan device, with host tensors in and out: what the per-layer
// tests compare with the naive CPU reference (dlsd/net/reference.hpp). The network itself
// (backend.hpp) records the same dispatches without host round trips.
#pragma once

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
