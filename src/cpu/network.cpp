#include "network.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <thread>

#include "dlsd/error.hpp"

namespace dlsd::cpu {

namespace {

int find_index(const net::Weights& w, const std::string& name, const std::vector<int64_t>& shape) {
  for (std::size_t i = 0; i < w.tensors.size(); ++i) {
    const auto& t = w.tensors[i];
    if (t.name != name) continue;
    if (t.shape != shape || std::int64_t(t.data.size()) != t.numel()) {
      std::string got;
      for (auto s : t.shape) got += std::to_string(s) + " ";
      fail(ErrorKind::Input,
           "cpu engine: weight '" + name + "' has shape [ " + got + "], not the one the network needs");
    }
    return int(i);
  }
  fail(ErrorKind::Input, "cpu engine: weight '" + name + "' is missing");
}

void bind_convbn(const net::Weights& w, ConvBn& L, const std::string& conv, const std::string& bn, int cin,
                 int cout) {
  L.cin = cin;
  L.cout = cout;
  const int64_t co = L.cout;
  L.w = find_index(w, conv + ".weight", {co, cin, 3, 3});
  L.b = find_index(w, conv + ".bias", {co});
  L.gamma = find_index(w, bn + ".weight", {co});
  L.beta = find_index(w, bn + ".bias", {co});
  L.rmean = find_index(w, bn + ".running_mean", {co});
  L.rvar = find_index(w, bn + ".running_var", {co});
}

void bind_block(const net::Weights& w, Block& B, const net::BlockSpec& s) {
  bind_convbn(w, B.a, s.prefix + ".0", s.prefix + ".2", s.cin, s.cmid);
  bind_convbn(w, B.b, s.prefix + ".3", s.prefix + ".5", s.cmid, s.cout);
}

float* grow(std::vector<float>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

float sigmoid(float z) {
  return 1.f / (1.f + std::exp(-z));
}

}  // namespace

UNet::UNet(net::Weights& w, const CpuOptions& o) : w_(w) {
  threads_ = o.threads > 0 ? o.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  ws_.threads = threads_;
  ws_.winograd_min_pixels = o.winograd_min_pixels;
  ws_.force_gemm = o.force_gemm;
  net::validate_config(w.config);
  arch_ = net::architecture(w.config);
  blocks_.resize(arch_.size());
  for (std::size_t i = 0; i < arch_.size(); ++i) {
    const net::BlockSpec& spec = arch_[i];
    Block& B = blocks_[i];
    bind_block(w, B, spec);
    if (spec.output != net::HeadOutput::None) {
      B.w1 = find_index(w, spec.prefix + ".6.weight", {1, B.b.cout, 1, 1});
      B.b1 = find_index(w, spec.prefix + ".6.bias", {1});
    }
  }
}

void UNet::convbn_forward(ConvBn& L, const float* x, Shape xs) {
  L.out_shape = {xs.n, L.cout, xs.h, xs.w};
  const std::size_t n = L.out_shape.numel(), c = std::size_t(L.cout);
  L.out.resize(n);
  L.act.resize(n);
  L.mean.resize(c);
  L.var.resize(c);
  L.invstd.resize(c);
  conv3x3_forward(x, xs, p(L.w), p(L.b), L.cout, L.act.data(), ws_, {true, nullptr, nullptr});
  bn_train_forward(L.act.data(), L.out_shape, p(L.gamma), p(L.beta), eps_, L.out.data(), L.mean.data(),
                   L.var.data(), L.invstd.data(), threads_);
  // Running statistics: PyTorch uses the unbiased batch variance here.
  const double m = double(xs.n) * double(L.out_shape.plane());
  const float unbias = m > 1 ? float(m / (m - 1)) : 1.f;
  float *rm = pm(L.rmean), *rv = pm(L.rvar);
  for (std::size_t i = 0; i < c; ++i) {
    rm[i] = (1 - momentum_) * rm[i] + momentum_ * L.mean[i];
    rv[i] = (1 - momentum_) * rv[i] + momentum_ * L.var[i] * unbias;
  }
}

const float* UNet::block_forward(Block& B, const float* x, Shape xs) {
  convbn_forward(B.a, x, xs);
  convbn_forward(B.b, B.a.out.data(), B.a.out_shape);
  return B.b.out.data();
}

const float* UNet::block_input(std::size_t i) const {
  const net::BlockSpec& spec = arch_[i];
  if (spec.input == net::BlockInput::Image) return x_.data();
  if (spec.input == net::BlockInput::Direct) return blocks_[std::size_t(spec.from)].b.out.data();
  return blocks_[i].in.data();
}

void UNet::forward_train(const float* x, int n, int h, int w, std::vector<float>& df_norm,
                         std::vector<float>& line_level) {
  if (n < 1) fail(ErrorKind::Usage, "cpu engine: empty input batch");
  net::check_input_size(w_.config, w, h);
  ws_.keep_prepared = false;  // train mode: the weights change between calls
  x_shape_ = {n, 1, h, w};
  last_train_ = true;
  timings_.clear();
  auto t0 = std::chrono::steady_clock::now();
  x_.assign(x, x + x_shape_.numel());
  const Block *df = nullptr, *af = nullptr;
  for (std::size_t i = 0; i < arch_.size(); ++i) {
    const net::BlockSpec& spec = arch_[i];
    Block& B = blocks_[i];
    const Block* from = spec.from >= 0 ? &blocks_[std::size_t(spec.from)] : nullptr;
    const Shape fs = from ? from->b.out_shape : x_shape_;
    B.in_shape = fs;
    if (spec.input == net::BlockInput::Pool) {
      B.in_shape = {n, fs.c, fs.h / 2, fs.w / 2};
      B.in.resize(B.in_shape.numel());
      avgpool2_forward(from->b.out.data(), fs, B.in.data(), threads_);
    } else if (spec.input == net::BlockInput::UpCat) {
      const Shape sk = blocks_[std::size_t(spec.skip)].b.out_shape;
      B.in_shape = {n, fs.c + sk.c, sk.h, sk.w};
      B.in.resize(B.in_shape.numel());
      // Concatenation order [upsampled decoder tensor, encoder skip] (facts 1.2).
      upsample_bilinear_forward(from->b.out.data(), fs, sk.h, sk.w, B.in.data(),
                                std::size_t(B.in_shape.c) * B.in_shape.plane(), threads_);
      copy_channels(blocks_[std::size_t(spec.skip)].b.out.data(), sk, B.in.data(), B.in_shape.c, fs.c);
    }
    const float* out = block_forward(B, block_input(i), B.in_shape);
    if (spec.output != net::HeadOutput::None) {
      const Shape s = B.b.out_shape;
      B.z.resize(std::size_t(s.n) * s.plane());
      conv1x1_forward(out, s, p(B.w1), p(B.b1), 1, B.z.data());
      (spec.output == net::HeadOutput::DistanceField ? df : af) = &B;
    }
    const auto t1 = std::chrono::steady_clock::now();  // per-block timing (Backend::last_timings)
    timings_.push_back({spec.name, std::chrono::duration<double, std::milli>(t1 - t0).count()});
    t0 = t1;
  }
  const std::size_t total = x_shape_.numel();
  df_norm.resize(total);
  line_level.resize(total);
  constexpr float kPi = std::numbers::pi_v<float>;
  for (std::size_t i = 0; i < total; ++i) {
    df_norm[i] = std::max(df->z[i], 0.f);
    line_level[i] = kPi * sigmoid(af->z[i]);
  }
}

void UNet::convbn_backward(ConvBn& L, const float* x, Shape xs, const float* dout, float* dx,
                           std::vector<std::vector<float>>& g) {
  float* dz = grow(scratch_dz_, L.out_shape.numel());
  bn_train_backward(L.act.data(), L.out_shape, p(L.gamma), L.mean.data(), L.invstd.data(), dout, dz,
                    g[std::size_t(L.gamma)].data(), g[std::size_t(L.beta)].data(), true, threads_);
  conv3x3_backward(x, xs, p(L.w), L.cout, dz, dx, g[std::size_t(L.w)].data(), g[std::size_t(L.b)].data(),
                   ws_);
}

void UNet::block_backward(Block& B, const float* x, Shape xs, const float* dout, float* dx,
                          std::vector<std::vector<float>>& g) {
  float* mid = grow(scratch_mid_, B.a.out_shape.numel());
  convbn_backward(B.b, B.a.out.data(), B.a.out_shape, dout, mid, g);
  convbn_backward(B.a, x, xs, mid, dx, g);
}

float* UNet::grad_of(int from) {
  Block& F = blocks_[std::size_t(from)];
  const std::size_t n = F.b.out_shape.numel();
  float* d = grow(F.d, n);
  if (!F.has_d) std::fill_n(d, n, 0.f);
  F.has_d = true;
  return d;
}

void UNet::input_backward(std::size_t i, const float* dx) {
  const net::BlockSpec& spec = arch_[i];
  const Shape is = blocks_[i].in_shape;
  switch (spec.input) {
    case net::BlockInput::Image:
      break;
    case net::BlockInput::Direct: {  // consumers' gradients add up (both heads read deblock1)
      float* d = grad_of(spec.from);
      for (std::size_t k = 0; k < is.numel(); ++k) d[k] += dx[k];
      break;
    }
    case net::BlockInput::Pool:
      avgpool2_backward(blocks_[std::size_t(spec.from)].b.out_shape, dx, grad_of(spec.from), threads_);
      break;
    case net::BlockInput::UpCat: {
      const Shape fs = blocks_[std::size_t(spec.from)].b.out_shape;
      upsample_bilinear_backward(fs, is.h, is.w, dx, std::size_t(is.c) * is.plane(), grad_of(spec.from),
                                 threads_);
      add_channels_back(dx, is.c, fs.c, blocks_[std::size_t(spec.skip)].b.out_shape, grad_of(spec.skip),
                        threads_);
      break;
    }
  }
}

void UNet::backward(const std::vector<float>& g_df_norm, const std::vector<float>& g_line_level,
                    std::vector<std::vector<float>>& grads) {
  if (!last_train_) fail(ErrorKind::Internal, "cpu engine: backward needs a train-mode forward first");
  grads.resize(w_.tensors.size());
  for (std::size_t i = 0; i < grads.size(); ++i) grads[i].assign(w_.tensors[i].data.size(), 0.f);
  const std::size_t total = x_shape_.numel();
  if (g_df_norm.size() != total || g_line_level.size() != total)
    fail(ErrorKind::Internal, "cpu engine: backward without a matching train-mode forward");
  constexpr float kPi = std::numbers::pi_v<float>;
  for (auto& B : blocks_) B.has_d = false;
  // Blocks in reverse order: each one's output gradient is complete when it is reached.
  for (std::size_t i = arch_.size(); i-- > 0;) {
    const net::BlockSpec& spec = arch_[i];
    Block& B = blocks_[i];
    const Shape os = B.b.out_shape;
    const float* dout = B.d.data();
    if (spec.output != net::HeadOutput::None) {
      std::vector<float>& dz = B.d;  // d loss / d z, then through the 1x1 conv
      dz.resize(total);
      for (std::size_t k = 0; k < total; ++k)
        if (spec.output == net::HeadOutput::DistanceField) {
          dz[k] = B.z[k] > 0.f ? g_df_norm[k] : 0.f;
        } else {
          const float sg = sigmoid(B.z[k]);
          dz[k] = g_line_level[k] * kPi * sg * (1.f - sg);
        }
      float* dh = grow(head_grad_, os.numel());
      conv1x1_backward(B.b.out.data(), os, p(B.w1), 1, dz.data(), dh, grads[std::size_t(B.w1)].data(),
                       grads[std::size_t(B.b1)].data());
      dout = dh;
    } else if (!B.has_d) {
      fail(ErrorKind::Internal, "cpu engine: block '" + spec.name + "' feeds nothing");
    }
    float* dx = spec.input == net::BlockInput::Image ? nullptr : grow(d_in_, B.in_shape.numel());
    block_backward(B, block_input(i), B.in_shape, dout, dx, grads);
    input_backward(i, dx);
  }
}

void UNet::release() {
  auto drop = [](std::vector<float>& v) { std::vector<float>().swap(v); };
  for (auto& B : blocks_) {
    for (auto* l : {&B.a, &B.b}) {
      drop(l->act);
      drop(l->out);
    }
    for (auto* v : {&B.in, &B.z, &B.d}) drop(*v);
  }
  for (auto* v : {&d_in_, &head_grad_, &scratch_dz_, &scratch_mid_, &x_}) drop(*v);
  Workspace fresh;
  fresh.threads = ws_.threads;
  fresh.winograd_min_pixels = ws_.winograd_min_pixels;
  fresh.force_gemm = ws_.force_gemm;
  fresh.max_isa = ws_.max_isa;
  ws_ = std::move(fresh);
  arena_.release();
}

void UNet::weights_changed() {
  ws_.prepared.clear();
}

}  // namespace dlsd::cpu
