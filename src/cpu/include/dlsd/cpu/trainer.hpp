// Training of the DeepLSD network on the CPU (issues 5 and 10): forward in train mode, the loss of
// facts 6.4, backward to every parameter, and Adam with PyTorch's defaults (facts 6.3).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "dlsd/cpu/backend.hpp"
#include "dlsd/cpu/loss.hpp"
#include "dlsd/net/model.hpp"

namespace dlsd::cpu {

// One batch, all arrays row-major and contiguous: images [n, h, w] in [0, 1]; gt_df [n, h, w] in
// pixels; gt_af [n, h, w] in radians [0, pi); valid [n, h, w] (1 inside the homography warp,
// 0 outside) or null when every pixel is valid.
struct TrainBatch {
  int n = 0, h = 0, w = 0;
  const float* images = nullptr;
  const float* gt_df = nullptr;
  const float* gt_af = nullptr;
  const float* valid = nullptr;
};

// torch.optim.Adam defaults (no weight decay, no amsgrad).
struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

// Optimizer state, parallel to Weights::tensors (m and v are empty for the running statistics).
struct AdamState {
  int64_t step = 0;
  std::vector<std::vector<float>> m, v;
};

// One Adam update of n values exactly as PyTorch 1.13's single-tensor Adam: m = b1 m + (1-b1) g,
// v = b2 v + (1-b2) g^2, p -= lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps).
// `step` is the step count after this update (t >= 1).
void adam_update(float* p, const float* g, float* m, float* v, std::size_t n, int64_t step,
                 const AdamOptions& opt);

// Holds the weights (parameters + BatchNorm running statistics), their gradients, the Adam state
// and every activation buffer of the last forward. Not thread-safe; buffers are reused between
// steps of the same batch shape.
class Trainer {
 public:
  explicit Trainer(const net::Weights& init, const AdamOptions& adam = {}, const CpuOptions& engine = {});
  ~Trainer();
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  // Train-mode forward (batch statistics, running statistics updated with momentum 0.1), loss
  // and backward: gradients() then holds d loss / d parameter. Weights are not changed.
  LossValues forward_backward(const TrainBatch& batch);
  // Applies one Adam step with the stored gradients.
  void adam_step();
  // forward_backward + adam_step.
  LossValues train_step(const TrainBatch& batch);
  // Loss with eval-mode BatchNorm (validation): no gradients, running statistics untouched.
  LossValues evaluate(const TrainBatch& batch);

  const net::Weights& weights() const;
  // Parallel to weights().tensors; zero for the running statistics.
  const std::vector<std::vector<float>>& gradients() const;
  // False for BatchNorm running statistics (not optimized).
  bool trainable(std::size_t tensor_index) const;
  // Network outputs of the last forward, [n, h, w]: df_norm (DF = r * exp(-df_norm)) and
  // line_level (AF in radians).
  const std::vector<float>& last_df_norm() const;
  const std::vector<float>& last_line_level() const;

  double learning_rate() const;
  void set_learning_rate(double lr);  // for ReduceLROnPlateau (facts 6.3)
  const AdamState& adam_state() const;
  void set_adam_state(AdamState state);  // checkpoint resume; shapes are checked
  // Replaces weights (same names and shapes; e.g. on resume).
  void set_weights(const net::Weights& w);
  // Frees activation buffers (e.g. before a long validation at another size).
  void release_buffers();

 private:
  struct Impl;
  std::unique_ptr<Impl> d_;
};

}  // namespace dlsd::cpu
