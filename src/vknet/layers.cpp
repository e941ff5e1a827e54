#include "dlsd/vknet/layers.hpp"

#include <algorithm>
#include <optional>
#include <string>

#include "dlsd/error.hpp"
#include "ops.hpp"

namespace dlsd::vknet {

namespace {
constexpr uint32_t kNaN = 0x7fc00000u;  // arena fill: a border the shaders forget shows as NaN
constexpr uint64_t kAlign = 256;
uint64_t align_up(uint64_t v) {
  return (v + kAlign - 1) / kAlign * kAlign;
}
}  // namespace

struct LayerRunner::Impl {
  rt::Context ctx;
  Kernels kernels;
  ConvVariant variant = ConvVariant::Auto;
  double last_ms = 0;
  void timed(rt::CommandList& cl) {
    cl.run();
    last_ms = 0;
    for (const auto& t : cl.timings()) last_ms += t.ms;
  }
  explicit Impl(const rt::Context& c) : ctx(c.core()), kernels(ctx) {}

  // A fresh NaN-filled arena with one slot per tensor size in `bytes`.
  struct Arena {
    std::optional<rt::Buffer> buf;
    std::vector<uint64_t> offsets;
  };
  Arena arena(const std::vector<uint64_t>& bytes) {
    Arena a;
    uint64_t off = 0;
    for (uint64_t b : bytes) {
      a.offsets.push_back(off);
      off = align_up(off + b);
    }
    a.buf.emplace(ctx, off, rt::BufferKind::Device, "layer-test-arena");
    a.buf->fill(kNaN);
    return a;
  }
  std::vector<float> download(const rt::Buffer& b, uint64_t off, uint64_t bytes) {
    std::vector<float> v(bytes / 4);
    b.download(std::span<float>(v), off);
    return v;
  }
};

LayerRunner::LayerRunner(const rt::Context& ctx) : impl_(std::make_unique<Impl>(ctx)) {}
LayerRunner::~LayerRunner() = default;

void LayerRunner::set_conv_variant(int variant) {
  if (variant < -1 || variant >= kConvVariants)
    fail(ErrorKind::Usage, "LayerRunner::set_conv_variant: no variant " + std::to_string(variant));
  impl_->variant = static_cast<ConvVariant>(variant);
}
int LayerRunner::conv_variants() {
  return kConvVariants;
}
const char* LayerRunner::conv_variant_name(int variant) {
  return vknet::conv_variant_name(static_cast<ConvVariant>(variant));
}
void LayerRunner::set_storage_limit(uint64_t bytes) {
  impl_->kernels.max_storage_range =
      std::min<uint64_t>(bytes, impl_->ctx.info().limits.max_storage_buffer_range);
}
double LayerRunner::last_ms() const {
  return impl_->last_ms;
}

net::ref::NCHW LayerRunner::conv3x3(const net::ref::NCHW& x, const net::Tensor& weight,
                                    const net::Tensor& bias, const BnParams* bn) {
  if (x.n != 1 || weight.shape.size() != 4 || weight.shape[1] != x.c)
    fail(ErrorKind::Internal, "LayerRunner::conv3x3: shapes do not match");
  const int cout = static_cast<int>(weight.shape[0]);
  const int cin4 = c4_of(x.c), cout4 = c4_of(cout);
  auto& I = *impl_;
  const auto map = identity_map(x.c);
  auto a = I.arena({tensor_bytes(cin4, x.w, x.h), tensor_bytes(cout4, x.w, x.h)});
  const auto wts = pack_conv3x3(weight, map, cin4);
  const auto epi = pack_epilogue(bias, bn, cout);
  rt::Buffer wb(I.ctx, align_up(wts.size() * 4) + epi.size() * 4);
  wb.upload(std::span<const float>(wts), 0);
  wb.upload(std::span<const float>(epi), align_up(wts.size() * 4));
  rt::TexelView wv(I.ctx, wb, 0, wts.size() * 4), ev(I.ctx, wb, align_up(wts.size() * 4), epi.size() * 4);
  a.buf->upload(std::span<const float>(pack_activation(x, map, cin4)), a.offsets[0]);
  const DevTensor in = make_tensor(I.ctx, *a.buf, a.offsets[0], cin4, x.w, x.h);
  const DevTensor out = make_tensor(I.ctx, *a.buf, a.offsets[1], cout4, x.w, x.h);
  rt::CommandList cl(I.ctx);
  record_conv(cl, I.kernels, in, out, {&wv, &ev, cin4, cout4, bn != nullptr, I.variant, x.c}, "conv3x3");
  I.timed(cl);
  return unpack_activation(I.download(*a.buf, a.offsets[1], tensor_bytes(cout4, x.w, x.h)), cout, x.w, x.h);
}

net::ref::NCHW LayerRunner::avgpool2(const net::ref::NCHW& x) {
  auto& I = *impl_;
  const int c4 = c4_of(x.c), wo = x.w / 2, ho = x.h / 2;
  auto a = I.arena({tensor_bytes(c4, x.w, x.h), tensor_bytes(c4, wo, ho)});
  a.buf->upload(std::span<const float>(pack_activation(x, identity_map(x.c), c4)), a.offsets[0]);
  const DevTensor in = make_tensor(I.ctx, *a.buf, a.offsets[0], c4, x.w, x.h);
  const DevTensor out = make_tensor(I.ctx, *a.buf, a.offsets[1], c4, wo, ho);
  rt::CommandList cl(I.ctx);
  record_pool(cl, I.kernels, in, out, "avgpool2");
  I.timed(cl);
  return unpack_activation(I.download(*a.buf, a.offsets[1], tensor_bytes(c4, wo, ho)), x.c, wo, ho);
}

net::ref::NCHW LayerRunner::upsample_concat(const net::ref::NCHW& dec, const net::ref::NCHW& skip) {
  auto& I = *impl_;
  const int c4d = c4_of(dec.c), c4s = c4_of(skip.c);
  auto a = I.arena({tensor_bytes(c4d, dec.w, dec.h), tensor_bytes(c4s, skip.w, skip.h),
                    tensor_bytes(c4d + c4s, skip.w, skip.h)});
  a.buf->upload(std::span<const float>(pack_activation(dec, identity_map(dec.c), c4d)), a.offsets[0]);
  a.buf->upload(std::span<const float>(pack_activation(skip, identity_map(skip.c), c4s)), a.offsets[1]);
  const DevTensor d = make_tensor(I.ctx, *a.buf, a.offsets[0], c4d, dec.w, dec.h);
  const DevTensor s = make_tensor(I.ctx, *a.buf, a.offsets[1], c4s, skip.w, skip.h);
  const DevTensor out = make_tensor(I.ctx, *a.buf, a.offsets[2], c4d + c4s, skip.w, skip.h);
  rt::CommandList cl(I.ctx);
  record_upcat(cl, I.kernels, d, s, out, UpcatGeometry::untiled(d, s), "upcat");
  I.timed(cl);
  // Unpack through the concat map: packed channel of each PyTorch channel.
  const auto texels = I.download(*a.buf, a.offsets[2], tensor_bytes(c4d + c4s, skip.w, skip.h));
  const auto all = unpack_activation(texels, (c4d + c4s) * 4, skip.w, skip.h);
  const auto map = concat_map(dec.c, skip.c);
  net::ref::NCHW y(1, dec.c + skip.c, skip.h, skip.w);
  for (int c = 0; c < y.c; ++c)
    for (int yy = 0; yy < y.h; ++yy)
      for (int xx = 0; xx < y.w; ++xx) y.at(0, c, yy, xx) = all.at(0, map[static_cast<size_t>(c)], yy, xx);
  return y;
}

std::pair<Image<float>, Image<float>> LayerRunner::heads(const net::ref::NCHW& df_feat,
                                                         const net::ref::NCHW& af_feat,
                                                         const net::Tensor& df_w, const net::Tensor& df_b,
                                                         const net::Tensor& af_w, const net::Tensor& af_b,
                                                         float r) {
  auto& I = *impl_;
  const int c4 = c4_of(df_feat.c), w = df_feat.w, h = df_feat.h;
  auto a = I.arena({tensor_bytes(c4, w, h), tensor_bytes(c4, w, h), static_cast<uint64_t>(w) * h * 8});
  a.buf->upload(std::span<const float>(pack_activation(df_feat, identity_map(df_feat.c), c4)), a.offsets[0]);
  a.buf->upload(std::span<const float>(pack_activation(af_feat, identity_map(af_feat.c), c4)), a.offsets[1]);
  const auto hw = pack_heads(df_w, df_b, af_w, af_b);
  rt::Buffer wb(I.ctx, hw.size() * 4);
  wb.upload(std::span<const float>(hw));
  rt::TexelView wv(I.ctx, wb, 0, hw.size() * 4);
  rt::Buffer out(I.ctx, static_cast<uint64_t>(w) * h * 8);
  const DevTensor d = make_tensor(I.ctx, *a.buf, a.offsets[0], c4, w, h);
  const DevTensor af = make_tensor(I.ctx, *a.buf, a.offsets[1], c4, w, h);
  rt::CommandList cl(I.ctx);
  record_heads(cl, I.kernels, d, af, wv, out, r);
  I.timed(cl);
  Image<float> dfi(w, h), afi(w, h);
  const size_t n = static_cast<size_t>(w) * h;
  out.download(std::span<float>(dfi.data(), n), 0);
  out.download(std::span<float>(afi.data(), n), n * 4);
  return {std::move(dfi), std::move(afi)};
}

}  // namespace dlsd::vknet
