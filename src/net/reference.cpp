// Naive reference layers (facts 1.2-1.5). Loop orders keep the innermost loop over contiguous x so
// that the compiler vectorises it; nothing else is optimised.
#include "dlsd/net/reference.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"

namespace dlsd::net::ref {

namespace {

std::string dims(const NCHW& x) {
  std::string s = "[";
  for (int v : {x.n, x.c, x.h, x.w}) s += std::to_string(v) + ",";
  s.back() = ']';
  return s;
}

void check(bool ok, const std::string& what) {
  if (!ok) fail(ErrorKind::Internal, "reference: " + what);
}

// Zero-padded copy of channel plane (n, c) of x, p pixels on each side.
void pad_plane(const NCHW& x, int in, int ic, int p, std::vector<float>& out) {
  const int pw = x.w + 2 * p;
  out.assign(size_t(pw) * (x.h + 2 * p), 0.0f);
  const float* src = x.plane(in, ic);
  for (int y = 0; y < x.h; ++y)
    std::copy(src + size_t(y) * x.w, src + size_t(y + 1) * x.w, &out[size_t(y + p) * pw + p]);
}

}  // namespace

NCHW conv2d(const NCHW& x, const Tensor& weight, const Tensor& bias) {
  check(weight.shape.size() == 4 && weight.shape[1] == x.c && weight.shape[2] == weight.shape[3] &&
            weight.shape[2] % 2 == 1,
        "conv2d: weight '" + weight.name + "' does not fit input " + dims(x));
  const int cout = int(weight.shape[0]), cin = x.c, k = int(weight.shape[2]), p = k / 2;
  check(bias.shape == std::vector<int64_t>{cout}, "conv2d: bias '" + bias.name + "' does not fit");
  NCHW y(x.n, cout, x.h, x.w);
  const int pw = x.w + 2 * p;
  std::vector<std::vector<float>> padded(static_cast<size_t>(cin));
  for (int n = 0; n < x.n; ++n) {
    for (int ci = 0; ci < cin; ++ci) pad_plane(x, n, ci, p, padded[size_t(ci)]);
    for (int co = 0; co < cout; ++co) {
      float* out = y.plane(n, co);
      std::fill(out, out + size_t(x.h) * x.w, bias.data[size_t(co)]);
      for (int ci = 0; ci < cin; ++ci) {
        const float* wk = &weight.data[(size_t(co) * cin + ci) * k * k];
        const float* in = padded[size_t(ci)].data();
        for (int yy = 0; yy < x.h; ++yy) {
          float* orow = out + size_t(yy) * x.w;
          if (k == 3) {
            // out(y, x) += sum_{ky,kx} w[ky][kx] * in_padded(y + ky, x + kx)
            const float* r0 = in + size_t(yy) * pw;
            const float* r1 = r0 + pw;
            const float* r2 = r1 + pw;
            for (int xx = 0; xx < x.w; ++xx)
              orow[xx] += wk[0] * r0[xx] + wk[1] * r0[xx + 1] + wk[2] * r0[xx + 2] + wk[3] * r1[xx] +
                          wk[4] * r1[xx + 1] + wk[5] * r1[xx + 2] + wk[6] * r2[xx] + wk[7] * r2[xx + 1] +
                          wk[8] * r2[xx + 2];
          } else {
            for (int ky = 0; ky < k; ++ky)
              for (int kx = 0; kx < k; ++kx) {
                const float wv = wk[ky * k + kx];
                const float* r = in + size_t(yy + ky) * pw + kx;
                for (int xx = 0; xx < x.w; ++xx) orow[xx] += wv * r[xx];
              }
          }
        }
      }
    }
  }
  return y;
}

void relu_inplace(NCHW& x) {
  for (auto& v : x.data) v = std::max(v, 0.0f);
}

void sigmoid_inplace(NCHW& x) {
  for (auto& v : x.data) v = 1.0f / (1.0f + std::exp(-v));
}

void batchnorm_inplace(NCHW& x, const Tensor& gamma, const Tensor& beta, const Tensor& mean,
                       const Tensor& var, float eps) {
  const std::vector<int64_t> c{x.c};
  check(gamma.shape == c && beta.shape == c && mean.shape == c && var.shape == c,
        "batchnorm: parameters '" + gamma.name + "' do not fit input " + dims(x));
  for (int n = 0; n < x.n; ++n)
    for (int ic = 0; ic < x.c; ++ic) {
      const size_t i = size_t(ic);
      const float inv = 1.0f / std::sqrt(var.data[i] + eps);
      float* p = x.plane(n, ic);
      for (size_t k = 0; k < size_t(x.h) * x.w; ++k)
        p[k] = (p[k] - mean.data[i]) * inv * gamma.data[i] + beta.data[i];
    }
}

NCHW conv3x3_relu_bn(const NCHW& x, const Tensor& weight, const Tensor& bias, const Tensor& gamma,
                     const Tensor& beta, const Tensor& mean, const Tensor& var) {
  check(weight.shape.size() == 4 && weight.shape[2] == 3 && weight.shape[3] == 3,
        "conv3x3_relu_bn: '" + weight.name + "' is not a 3x3 kernel");
  NCHW y = conv2d(x, weight, bias);
  relu_inplace(y);
  batchnorm_inplace(y, gamma, beta, mean, var, kBnEps);
  return y;
}

NCHW conv3x3_relu_bn(const NCHW& x, const Weights& w, const std::string& conv, const std::string& bn) {
  return conv3x3_relu_bn(x, w.at(conv + ".weight"), w.at(conv + ".bias"), w.at(bn + ".weight"),
                         w.at(bn + ".bias"), w.at(bn + ".running_mean"), w.at(bn + ".running_var"));
}

NCHW avgpool2(const NCHW& x) {
  NCHW y(x.n, x.c, x.h / 2, x.w / 2);
  for (int n = 0; n < x.n; ++n)
    for (int c = 0; c < x.c; ++c)
      for (int yy = 0; yy < y.h; ++yy)
        for (int xx = 0; xx < y.w; ++xx)
          y.at(n, c, yy, xx) = (x.at(n, c, 2 * yy, 2 * xx) + x.at(n, c, 2 * yy, 2 * xx + 1) +
                                x.at(n, c, 2 * yy + 1, 2 * xx) + x.at(n, c, 2 * yy + 1, 2 * xx + 1)) /
                               4.0f;
  return y;
}

namespace {

NCHW resample(const NCHW& x, const std::vector<LinearTap>& ty, const std::vector<LinearTap>& tx) {
  const int oh = int(ty.size()), ow = int(tx.size());
  NCHW y(x.n, x.c, oh, ow);
  for (int n = 0; n < x.n; ++n)
    for (int c = 0; c < x.c; ++c)
      for (int yy = 0; yy < oh; ++yy) {
        const LinearTap& a = ty[size_t(yy)];
        for (int xx = 0; xx < ow; ++xx) {
          const LinearTap& b = tx[size_t(xx)];
          y.at(n, c, yy, xx) = a.l0 * (b.l0 * x.at(n, c, a.i0, b.i0) + b.l1 * x.at(n, c, a.i0, b.i1)) +
                               a.l1 * (b.l0 * x.at(n, c, a.i1, b.i0) + b.l1 * x.at(n, c, a.i1, b.i1));
        }
      }
  return y;
}

}  // namespace

NCHW upsample_bilinear(const NCHW& x, int oh, int ow) {
  check(oh >= 1 && ow >= 1 && x.h >= 1 && x.w >= 1, "upsample: empty input " + dims(x));
  return resample(x, linear_taps(x.h, oh, x.h, oh, 0, 0), linear_taps(x.w, ow, x.w, ow, 0, 0));
}

NCHW concat_channels(const NCHW& a, const NCHW& b) {
  check(a.n == b.n && a.h == b.h && a.w == b.w, "concat: " + dims(a) + " vs " + dims(b));
  NCHW y(a.n, a.c + b.c, a.h, a.w);
  const size_t plane = size_t(a.h) * a.w;
  for (int n = 0; n < a.n; ++n) {
    std::copy(a.plane(n, 0), a.plane(n, 0) + plane * a.c, y.plane(n, 0));
    std::copy(b.plane(n, 0), b.plane(n, 0) + plane * b.c, y.plane(n, a.c));
  }
  return y;
}

NCHW upsample_concat(const NCHW& dec, const NCHW& skip) {
  return concat_channels(upsample_bilinear(dec, skip.h, skip.w), skip);
}

Image<float> df_transform(const NCHW& head, float r, int item) {
  check(head.c == 1 && item >= 0 && item < head.n, "df_transform: input " + dims(head));
  Image<float> out(head.w, head.h);
  const float* p = head.plane(item, 0);
  for (size_t i = 0; i < out.size(); ++i) out.data()[i] = r * std::exp(-p[i]);
  return out;
}

Image<float> af_transform(const NCHW& head, int item) {
  check(head.c == 1 && item >= 0 && item < head.n, "af_transform: input " + dims(head));
  Image<float> out(head.w, head.h);
  const float* p = head.plane(item, 0);
  const float pi = std::numbers::pi_v<float>;
  for (size_t i = 0; i < out.size(); ++i) out.data()[i] = pi / (1.0f + std::exp(-p[i]));
  return out;
}

NCHW from_image(ImageView<const float> img) {
  NCHW x(1, 1, img.height, img.width);
  for (int y = 0; y < img.height; ++y)
    for (int xx = 0; xx < img.width; ++xx) x.at(0, 0, y, xx) = img(xx, y);
  return x;
}

const NCHW& Trace::get(const std::string& name) const {
  for (const auto& [n, t] : layers)
    if (n == name) return t;
  fail(ErrorKind::Internal, "reference trace has no layer '" + name + "'");
}

namespace {

NCHW block(const Weights& w, const std::string& prefix, const NCHW& x) {
  return conv3x3_relu_bn(conv3x3_relu_bn(x, w, prefix + ".0", prefix + ".2"), w, prefix + ".3",
                         prefix + ".5");
}

void record(Trace* t, const std::string& name, const NCHW& x) {
  if (!t) return;
  const auto now = std::chrono::steady_clock::now();
  t->times.push_back({name, std::chrono::duration<double, std::milli>(now - t->mark).count()});
  t->mark = now;
  if (t->keep_tensors) t->layers.emplace_back(name, x);
}

}  // namespace

std::pair<NCHW, NCHW> forward_nchw(const Weights& w, const NCHW& x, Trace* trace, const TileGeometry* where) {
  check(x.c == 1 && x.h >= 1 && x.w >= 1, "forward: input " + dims(x) + " must be n x 1 x H x W");
  check_input_size(w.config, x.w, x.h);
  const TileGeometry g = where ? *where : TileGeometry::whole(x.w, x.h);
  // The blocks of architecture(), each reading what its spec says; cat([up(from -> skip), skip])
  // samples as the whole image does (tiling.hpp).
  const auto arch = architecture(w.config);
  std::vector<NCHW> out(arch.size());
  NCHW df, af;
  for (size_t i = 0; i < arch.size(); ++i) {
    const BlockSpec& b = arch[i];
    const NCHW* from = b.from >= 0 ? &out[size_t(b.from)] : &x;
    NCHW in;
    if (b.input == BlockInput::Pool) in = avgpool2(*from);
    if (b.input == BlockInput::UpCat) {
      const NCHW& skip = out[size_t(b.skip)];
      in = concat_channels(resample(*from, upsample_taps(x.h, g.full_h, g.y0, b.level),
                                    upsample_taps(x.w, g.full_w, g.x0, b.level)),
                           skip);
    }
    const NCHW& input = in.data.empty() ? *from : in;
    if (b.output == HeadOutput::None) {
      out[i] = block(w, b.prefix, input);
      record(trace, b.name, out[i]);
      continue;
    }
    NCHW head = conv2d(block(w, b.prefix, input), w.at(b.prefix + ".6.weight"), w.at(b.prefix + ".6.bias"));
    if (b.output == HeadOutput::DistanceField) relu_inplace(head);  // df_norm (facts 1.3: final ReLU)
    record(trace, b.name, head);
    (b.output == HeadOutput::DistanceField ? df : af) = std::move(head);
  }
  // Facts 1.4: DF = r exp(-df_norm); AF = pi sigmoid(logits).
  for (auto& v : df.data) v = w.config.r * std::exp(-v);
  sigmoid_inplace(af);
  for (auto& v : af.data) v *= std::numbers::pi_v<float>;
  record(trace, "df", df);
  record(trace, "af", af);
  return {std::move(df), std::move(af)};
}

}  // namespace dlsd::net::ref

namespace dlsd::net {

namespace {

void check_image(ImageView<const float> img) {
  if (img.empty()) fail(ErrorKind::Usage, "network input image is empty");
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      if (!std::isfinite(img(x, y)))
        fail(ErrorKind::Input,
             "network input pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") is not finite");
}

Image<float> to_image(const ref::NCHW& t) {
  Image<float> out(t.w, t.h);
  std::copy(t.data.begin(), t.data.begin() + std::ptrdiff_t(out.size()), out.data());
  return out;
}

class ReferenceBackend final : public Backend {
 public:
  explicit ReferenceBackend(Weights w) : w_(std::move(w)) { validate_weights(w_, "reference backend"); }
  std::string name() const override { return "reference"; }
  const NetConfig& config() const override { return w_.config; }
  Fields forward_tile(ImageView<const float> image01, const TileGeometry& where) override {
    check_image(image01);
    ref::Trace trace;
    trace.keep_tensors = false;
    auto [df, af] = ref::forward_nchw(w_, ref::from_image(image01), &trace, &where);
    times_ = std::move(trace.times);
    return {to_image(df), to_image(af)};
  }
  std::vector<LayerTime> last_timings() const override { return times_; }
  // The naive reference keeps every tensor alive: a rough bound, its budget is unlimited.
  uint64_t memory_need(int w, int h) const override { return uint64_t(w) * uint64_t(h) * 4 * 2048; }
  uint64_t default_memory_budget() const override { return 0; }

 private:
  Weights w_;
  std::vector<LayerTime> times_;
};

}  // namespace

Fields reference_forward(const Weights& w, ImageView<const float> image01) {
  check_image(image01);
  auto [df, af] = ref::forward_nchw(w, ref::from_image(image01));
  return {to_image(df), to_image(af)};
}

std::unique_ptr<Backend> make_reference_backend(Weights w) {
  return std::make_unique<ReferenceBackend>(std::move(w));
}

}  // namespace dlsd::net
