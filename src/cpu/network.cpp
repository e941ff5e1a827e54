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

// Output channels of the conv `prefix.weight` (any shape; validated by find_index afterwards).
int out_channels(const net::Weights& w, const std::string& name) {
  const auto* t = w.find(name);
  if (!t || t->shape.size() != 4 || t->shape[0] <= 0)
    fail(ErrorKind::Input, "cpu engine: weight '" + name + "' is missing or not 4-D");
  return int(t->shape[0]);
}

void bind_convbn(const net::Weights& w, ConvBn& L, const std::string& conv, const std::string& bn, int cin) {
  L.cin = cin;
  L.cout = out_channels(w, conv + ".weight");
  const int64_t co = L.cout;
  L.w = find_index(w, conv + ".weight", {co, cin, 3, 3});
  L.b = find_index(w, conv + ".bias", {co});
  L.gamma = find_index(w, bn + ".weight", {co});
  L.beta = find_index(w, bn + ".bias", {co});
  L.rmean = find_index(w, bn + ".running_mean", {co});
  L.rvar = find_index(w, bn + ".running_var", {co});
}

void bind_block(const net::Weights& w, Block& B, const std::string& prefix, int cin) {
  bind_convbn(w, B.a, prefix + ".0", prefix + ".2", cin);
  bind_convbn(w, B.b, prefix + ".3", prefix + ".5", B.a.cout);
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
  int c = 1;
  for (int k = 0; k < 4; ++k) {
    bind_block(w, enc_[std::size_t(k)], "backbone.block" + std::to_string(k + 1), c);
    c = enc_[std::size_t(k)].b.cout;
  }
  bind_block(w, dec_[0], "backbone.deblock4", c);
  for (int j = 1; j < 4; ++j) {
    const int cin = dec_[std::size_t(j - 1)].b.cout + enc_[std::size_t(3 - j)].b.cout;
    bind_block(w, dec_[std::size_t(j)], "backbone.deblock" + std::to_string(4 - j), cin);
  }
  const int cb = dec_[3].b.cout;
  for (auto* h : {&df_, &af_}) {
    const std::string name = h == &df_ ? "df_head" : "angle_head";
    bind_block(w, h->blk, name, cb);
    h->w1 = find_index(w, name + ".6.weight", {1, h->blk.b.cout, 1, 1});
    h->b1 = find_index(w, name + ".6.bias", {1});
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

void UNet::head_forward(Head& H) {
  const ConvBn& last = dec_[3].b;
  const float* hb = block_forward(H.blk, last.out.data(), last.out_shape);
  const Shape s = H.blk.b.out_shape;
  H.z.resize(std::size_t(s.n) * s.plane());
  conv1x1_forward(hb, s, p(H.w1), p(H.b1), 1, H.z.data());
}

void UNet::forward_train(const float* x, int n, int h, int w, std::vector<float>& df_norm,
                         std::vector<float>& line_level) {
  if (n < 1 || h < 8 || w < 8)
    fail(ErrorKind::Usage, "cpu engine: input batch " + std::to_string(n) + " x " + std::to_string(h) +
                               " x " + std::to_string(w) +
                               " is too small (need N >= 1, H, W >= 8 for 3 poolings)");
  ws_.keep_prepared = false;  // train mode: the weights change between calls
  const Shape s{n, 1, h, w};
  last_train_ = true;
  timings_.clear();
  auto t0 = std::chrono::steady_clock::now();
  auto lap = [&](const char* name) {  // per-block timing (Backend::last_timings)
    const auto t1 = std::chrono::steady_clock::now();
    timings_.push_back({name, std::chrono::duration<double, std::milli>(t1 - t0).count()});
    t0 = t1;
  };
  static constexpr const char* kEnc[4] = {"block1", "block2", "block3", "block4"};
  static constexpr const char* kDec[4] = {"deblock4", "deblock3", "deblock2", "deblock1"};
  x_.assign(x, x + s.numel());
  block_forward(enc_[0], x_.data(), s);
  enc_shape_[0] = enc_[0].b.out_shape;
  lap(kEnc[0]);
  for (std::size_t k = 1; k < 4; ++k) {
    const Shape ps{n, enc_shape_[k - 1].c, enc_shape_[k - 1].h / 2, enc_shape_[k - 1].w / 2};
    pool_[k - 1].resize(ps.numel());
    avgpool2_forward(enc_[k - 1].b.out.data(), enc_shape_[k - 1], pool_[k - 1].data(), threads_);
    block_forward(enc_[k], pool_[k - 1].data(), ps);
    enc_shape_[k] = enc_[k].b.out_shape;
    lap(kEnc[k]);
  }
  block_forward(dec_[0], enc_[3].b.out.data(), enc_shape_[3]);
  lap(kDec[0]);
  for (std::size_t j = 1; j < 4; ++j) {
    const ConvBn& up = dec_[j - 1].b;
    const Shape sk = enc_shape_[3 - j];
    const Shape cs{n, up.cout + sk.c, sk.h, sk.w};
    cat_shape_[j - 1] = cs;
    auto& cat = cat_[j - 1];
    cat.resize(cs.numel());
    // Concatenation order [upsampled decoder tensor, encoder skip] (facts 1.2).
    upsample_bilinear_forward(up.out.data(), up.out_shape, sk.h, sk.w, cat.data(),
                              std::size_t(cs.c) * cs.plane(), threads_);
    copy_channels(enc_[3 - j].b.out.data(), sk, cat.data(), cs.c, up.cout);
    block_forward(dec_[j], cat.data(), cs);
    lap(kDec[j]);
  }
  head_forward(df_);
  lap("df_head");
  head_forward(af_);
  lap("angle_head");
  const std::size_t total = std::size_t(n) * s.plane();
  df_norm.resize(total);
  line_level.resize(total);
  constexpr float kPi = std::numbers::pi_v<float>;
  for (std::size_t i = 0; i < total; ++i) {
    df_norm[i] = std::max(df_.z[i], 0.f);
    line_level[i] = kPi * sigmoid(af_.z[i]);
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

void UNet::head_backward(Head& H, const std::vector<float>& dz, float* dx,
                         std::vector<std::vector<float>>& g) {
  const Shape s = H.blk.b.out_shape;
  std::vector<float>& dh = head_grad_;
  dh.resize(s.numel());
  conv1x1_backward(H.blk.b.out.data(), s, p(H.w1), 1, dz.data(), dh.data(), g[std::size_t(H.w1)].data(),
                   g[std::size_t(H.b1)].data());
  block_backward(H.blk, dec_[3].b.out.data(), dec_[3].b.out_shape, dh.data(), dx, g);
}

void UNet::backward(const std::vector<float>& g_df_norm, const std::vector<float>& g_line_level,
                    std::vector<std::vector<float>>& grads) {
  if (!last_train_) fail(ErrorKind::Internal, "cpu engine: backward needs a train-mode forward first");
  grads.resize(w_.tensors.size());
  for (std::size_t i = 0; i < grads.size(); ++i) grads[i].assign(w_.tensors[i].data.size(), 0.f);
  const std::size_t total = df_.z.size();
  if (g_df_norm.size() != total || g_line_level.size() != total)
    fail(ErrorKind::Internal, "cpu engine: backward without a matching train-mode forward");
  constexpr float kPi = std::numbers::pi_v<float>;
  std::vector<float>& dzdf = df_.dz;
  std::vector<float>& dzaf = af_.dz;
  dzdf.resize(total);
  dzaf.resize(total);
  for (std::size_t i = 0; i < total; ++i) {
    dzdf[i] = df_.z[i] > 0.f ? g_df_norm[i] : 0.f;
    const float sg = sigmoid(af_.z[i]);
    dzaf[i] = g_line_level[i] * kPi * sg * (1.f - sg);
  }
  // Both heads read the backbone output: their input gradients add up.
  const Shape s3 = dec_[3].b.out_shape;
  float* dd = grow(d_dec_[3], s3.numel());
  head_backward(df_, dzdf, dd, grads);
  float* tmp = grow(d_tmp_, s3.numel());
  head_backward(af_, dzaf, tmp, grads);
  for (std::size_t i = 0; i < s3.numel(); ++i) dd[i] += tmp[i];
  for (std::size_t k = 0; k < 3; ++k)
    std::fill_n(grow(d_enc_[k], enc_shape_[k].numel()), enc_shape_[k].numel(), 0.f);
  for (std::size_t j = 3; j >= 1; --j) {
    const Shape cs = cat_shape_[j - 1];
    float* dcat = grow(d_cat_, cs.numel());
    block_backward(dec_[j], cat_[j - 1].data(), cs, d_dec_[j].data(), dcat, grads);
    const ConvBn& up = dec_[j - 1].b;
    float* dup = grow(d_dec_[j - 1], up.out_shape.numel());
    std::fill_n(dup, up.out_shape.numel(), 0.f);
    upsample_bilinear_backward(up.out_shape, cs.h, cs.w, dcat, std::size_t(cs.c) * cs.plane(), dup, threads_);
    add_channels_back(dcat, cs.c, up.cout, enc_shape_[3 - j], d_enc_[3 - j].data(), threads_);
  }
  block_backward(dec_[0], enc_[3].b.out.data(), enc_shape_[3], d_dec_[0].data(),
                 grow(d_enc_[3], enc_shape_[3].numel()), grads);
  for (std::size_t k = 3; k >= 1; --k) {
    const Shape ps{enc_shape_[k - 1].n, enc_shape_[k - 1].c, enc_shape_[k - 1].h / 2,
                   enc_shape_[k - 1].w / 2};
    float* dp = grow(d_pool_, ps.numel());
    block_backward(enc_[k], pool_[k - 1].data(), ps, d_enc_[k].data(), dp, grads);
    avgpool2_backward(enc_shape_[k - 1], dp, d_enc_[k - 1].data(), threads_);
  }
  block_backward(enc_[0], x_.data(), {enc_shape_[0].n, 1, enc_shape_[0].h, enc_shape_[0].w}, d_enc_[0].data(),
                 nullptr, grads);
}

void UNet::release() {
  auto drop = [](std::vector<float>& v) { std::vector<float>().swap(v); };
  for (auto* arr : {&enc_, &dec_})
    for (auto& b : *arr)
      for (auto* l : {&b.a, &b.b}) {
        drop(l->act);
        drop(l->out);
      }
  for (auto* h : {&df_, &af_}) {
    for (auto* l : {&h->blk.a, &h->blk.b}) {
      drop(l->act);
      drop(l->out);
    }
    drop(h->z);
  }
  for (auto& v : pool_) drop(v);
  for (auto& v : cat_) drop(v);
  for (auto& v : d_enc_) drop(v);
  for (auto& v : d_dec_) drop(v);
  drop(d_cat_);
  drop(d_pool_);
  drop(d_tmp_);
  drop(head_grad_);
  drop(scratch_dz_);
  drop(scratch_mid_);
  drop(x_);
  Workspace fresh;
  fresh.threads = ws_.threads;
  fresh.winograd_min_pixels = ws_.winograd_min_pixels;
  fresh.force_gemm = ws_.force_gemm;
  ws_ = std::move(fresh);
  arena_.release();
}

void UNet::weights_changed() {
  ws_.prepared.clear();
}

}  // namespace dlsd::cpu
