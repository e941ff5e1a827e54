#include "dlsd/cpu/trainer.hpp"

#include <cmath>
#include <string>

#include "dlsd/cpu/kernels.hpp"
#include "dlsd/error.hpp"
#include "network.hpp"

namespace dlsd::cpu {

void adam_update(float* p, const float* g, float* m, float* v, std::size_t n, int64_t step,
                 const AdamOptions& opt) {
  const float b1 = float(opt.beta1), b2 = float(opt.beta2), eps = float(opt.eps);
  const double bc1 = 1.0 - std::pow(opt.beta1, double(step));
  const double bc2 = 1.0 - std::pow(opt.beta2, double(step));
  const float step_size = float(opt.lr / bc1);
  const float bc2_sqrt = float(std::sqrt(bc2));
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = m[i] * b1 + g[i] * (1.f - b1);
    v[i] = v[i] * b2 + g[i] * g[i] * (1.f - b2);
    const float denom = std::sqrt(v[i]) / bc2_sqrt + eps;
    p[i] -= step_size * (m[i] / denom);
  }
}

namespace {

bool is_running_stat(const std::string& name) {
  auto ends = [&](const std::string& s) {
    return name.size() >= s.size() && name.compare(name.size() - s.size(), s.size(), s) == 0;
  };
  return ends("running_mean") || ends("running_var");
}

void check_batch(const TrainBatch& b) {
  if (b.n < 1 || b.h < 8 || b.w < 8 || !b.images || !b.gt_df || !b.gt_af)
    fail(ErrorKind::Usage, "cpu trainer: bad batch (n=" + std::to_string(b.n) + ", h=" + std::to_string(b.h) +
                               ", w=" + std::to_string(b.w) +
                               "; need n >= 1, h, w >= 8 and images, gt_df, gt_af)");
}

}  // namespace

struct Trainer::Impl {
  Impl(const net::Weights& w, const AdamOptions& o, const CpuOptions& t)
      : weights(w), net(weights, t), adam(o) {}
  net::Weights weights;
  UNet net;
  AdamOptions adam;
  std::vector<std::vector<float>> grads;
  AdamState state;
  std::vector<float> df_norm, line_level, g_df, g_ll;
};

Trainer::Trainer(const net::Weights& init, const AdamOptions& adam, const CpuOptions& engine) {
  if (!(adam.lr >= 0) || !(adam.beta1 >= 0 && adam.beta1 < 1) || !(adam.beta2 >= 0 && adam.beta2 < 1) ||
      !(adam.eps > 0))
    fail(ErrorKind::Usage, "cpu trainer: invalid Adam options (lr " + std::to_string(adam.lr) + ")");
  if (engine.threads < 0)
    fail(ErrorKind::Usage, "cpu trainer: threads must be >= 0, got " + std::to_string(engine.threads));
  d_ = std::make_unique<Impl>(init, adam, engine);
  const auto& t = d_->weights.tensors;
  d_->grads.resize(t.size());
  d_->state.m.resize(t.size());
  d_->state.v.resize(t.size());
  for (std::size_t i = 0; i < t.size(); ++i) {
    d_->grads[i].assign(t[i].data.size(), 0.f);
    if (trainable(i)) {
      d_->state.m[i].assign(t[i].data.size(), 0.f);
      d_->state.v[i].assign(t[i].data.size(), 0.f);
    }
  }
}

Trainer::~Trainer() = default;

LossValues Trainer::forward_backward(const TrainBatch& b) {
  check_batch(b);
  auto& D = *d_;
  D.net.forward_train(b.images, b.n, b.h, b.w, D.df_norm, D.line_level);
  const std::size_t hw = std::size_t(b.h) * b.w;
  D.g_df.resize(D.df_norm.size());
  D.g_ll.resize(D.df_norm.size());
  const LossValues l = deeplsd_loss(b.n, hw, D.df_norm.data(), D.line_level.data(), b.gt_df, b.gt_af, b.valid,
                                    D.weights.config.r, D.g_df.data(), D.g_ll.data());
  D.net.backward(D.g_df, D.g_ll, D.grads);
  return l;
}

void Trainer::adam_step() {
  auto& D = *d_;
  ++D.state.step;
  for (std::size_t i = 0; i < D.weights.tensors.size(); ++i) {
    if (!trainable(i)) continue;
    auto& p = D.weights.tensors[i].data;
    adam_update(p.data(), D.grads[i].data(), D.state.m[i].data(), D.state.v[i].data(), p.size(), D.state.step,
                D.adam);
  }
  D.net.weights_changed();
}

LossValues Trainer::train_step(const TrainBatch& b) {
  const LossValues l = forward_backward(b);
  adam_step();
  return l;
}

LossValues Trainer::evaluate(const TrainBatch& b) {
  check_batch(b);
  auto& D = *d_;
  // Eval mode is the backend's forward (planned arena), image by image.
  const std::size_t hw = std::size_t(b.h) * std::size_t(b.w);
  D.df_norm.resize(std::size_t(b.n) * hw);
  D.line_level.resize(std::size_t(b.n) * hw);
  for (int i = 0; i < b.n; ++i)
    D.net.infer(b.images + std::size_t(i) * hw, b.h, b.w, net::TileGeometry::whole(b.w, b.h),
                D.df_norm.data() + std::size_t(i) * hw, D.line_level.data() + std::size_t(i) * hw);
  return deeplsd_loss(b.n, std::size_t(b.h) * b.w, D.df_norm.data(), D.line_level.data(), b.gt_df, b.gt_af,
                      b.valid, D.weights.config.r, nullptr, nullptr);
}

const net::Weights& Trainer::weights() const {
  return d_->weights;
}
const std::vector<std::vector<float>>& Trainer::gradients() const {
  return d_->grads;
}
bool Trainer::trainable(std::size_t i) const {
  return i < d_->weights.tensors.size() && !is_running_stat(d_->weights.tensors[i].name);
}
const std::vector<float>& Trainer::last_df_norm() const {
  return d_->df_norm;
}
const std::vector<float>& Trainer::last_line_level() const {
  return d_->line_level;
}
double Trainer::learning_rate() const {
  return d_->adam.lr;
}
void Trainer::set_learning_rate(double lr) {
  if (!(lr >= 0) || !std::isfinite(lr))
    fail(ErrorKind::Usage, "cpu trainer: learning rate must be >= 0, got " + std::to_string(lr));
  d_->adam.lr = lr;
}
const AdamState& Trainer::adam_state() const {
  return d_->state;
}

void Trainer::set_adam_state(AdamState s) {
  const auto& t = d_->weights.tensors;
  if (s.step < 0 || s.m.size() != t.size() || s.v.size() != t.size())
    fail(ErrorKind::Input, "cpu trainer: Adam state has " + std::to_string(s.m.size()) +
                               " tensors, the network " + std::to_string(t.size()));
  for (std::size_t i = 0; i < t.size(); ++i) {
    const std::size_t want = trainable(i) ? t[i].data.size() : 0;
    if (s.m[i].size() != want || s.v[i].size() != want)
      fail(ErrorKind::Input, "cpu trainer: Adam state of '" + t[i].name + "' has the wrong size");
  }
  d_->state = std::move(s);
}

void Trainer::set_weights(const net::Weights& w) {
  auto& t = d_->weights.tensors;
  if (w.tensors.size() != t.size())
    fail(ErrorKind::Input, "cpu trainer: set_weights got " + std::to_string(w.tensors.size()) +
                               " tensors, the network has " + std::to_string(t.size()));
  for (std::size_t i = 0; i < t.size(); ++i)
    if (w.tensors[i].name != t[i].name || w.tensors[i].shape != t[i].shape ||
        w.tensors[i].data.size() != t[i].data.size())
      fail(ErrorKind::Input, "cpu trainer: set_weights: tensor " + std::to_string(i) + " '" +
                                 w.tensors[i].name + "' does not match '" + t[i].name + "'");
  for (std::size_t i = 0; i < t.size(); ++i) t[i].data = w.tensors[i].data;
  d_->weights.config = w.config;
  d_->net.weights_changed();
}

void Trainer::release_buffers() {
  d_->net.release();
}

}  // namespace dlsd::cpu
