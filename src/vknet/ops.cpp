#include "ops.hpp"

#include <algorithm>

#include "dlsd/error.hpp"
#include "dlsd_shaders_unet/spirv.hpp"

namespace dlsd::vknet {

namespace {
using rt::Arg;
using rt::Binding;
constexpr Binding kTex = Binding::UniformTexelBuffer;
constexpr Binding kImg = Binding::StorageTexelBuffer;
constexpr Binding kBuf = Binding::StorageBuffer;
constexpr uint32_t kLinear = 64;
constexpr int kConvPixels = 8;  // pixels per lane of conv3x3.comp

uint32_t u(int v) {
  return static_cast<uint32_t>(v);
}
int plane(int w, int h) {
  return (w + 2) * (h + 2);
}

// A 1D job of n invocations as an x*y grid of workgroups within the per-axis limit (shaders:
// linear_index()). Invocations past n return early.
std::array<uint32_t, 3> linear_groups(const rt::Kernel& k, int n) {
  const uint32_t groups = (u(n) + k.desc().local_size[0] - 1) / k.desc().local_size[0];
  const uint32_t gx = std::min<uint32_t>(std::max<uint32_t>(groups, 1), 32768);
  return {gx, (groups + gx - 1) / gx, 1};
}
// Whole output planes of `out` per storage-buffer binding (0: not even one fits).
int planes_per_binding(const Kernels& k, const DevTensor& out) {
  const uint64_t plane_bytes = static_cast<uint64_t>(plane(out.w, out.h)) * out.texel_bytes;
  return k.max_storage_range > k.storage_align
             ? static_cast<int>(
                   std::min<uint64_t>((k.max_storage_range - k.storage_align) / plane_bytes, 1 << 30))
             : 0;
}
// Planes [plane0, plane0 + planes) of `out` as a storage-buffer range that starts at plane0's
// padded (0, 0), aligned down; *out_base = that texel's index in the range.
rt::BufferRange plane_range(const Kernels& k, const DevTensor& out, int plane0, int planes,
                            int32_t* out_base) {
  const uint64_t tb = out.texel_bytes, plane_bytes = static_cast<uint64_t>(plane(out.w, out.h)) * tb;
  const uint64_t start = out.write.offset() + kSlackTexels * tb + static_cast<uint64_t>(plane0) * plane_bytes;
  const uint64_t s0 = start / k.storage_align * k.storage_align;
  *out_base = static_cast<int32_t>((start - s0) / tb);
  return {out.write.buffer(), s0, start - s0 + static_cast<uint64_t>(planes) * plane_bytes};
}

// Workgroups over (padded column, padded row, texel plane) of a w x h tensor with c4 planes.
std::array<uint32_t, 3> plane_groups(const rt::Kernel& k, int w, int h, int c4) {
  return {(u(w + 2) + k.desc().local_size[0] - 1) / k.desc().local_size[0], u(h + 2), u(c4)};
}
}  // namespace

const char* conv_variant_name(ConvVariant v) {
  switch (v) {
    case ConvVariant::Row8:
      return "conv3x3";
    case ConvVariant::Flat8x1:
      return "conv3x3_r1";
    case ConvVariant::Flat8x2c4:
      return "conv3x3_r2c4";
    case ConvVariant::Flat8x3c4:
      return "conv3x3_r3c4";
    case ConvVariant::Flat8x3c4In1:
      return "conv3x3_r3c4i1";
    case ConvVariant::Flat8x3c4Ssbo:
      return "conv3x3_r3c4s";
    case ConvVariant::TiledP1:
      return "conv3x3_tiled_p1";
    case ConvVariant::TiledP2:
      return "conv3x3_tiled_p2";
    case ConvVariant::TiledP4:
      return "conv3x3_tiled_p4";
    case ConvVariant::Auto:
      break;
  }
  return "auto";
}

bool conv_is_tiled(ConvVariant v) {
  return v == ConvVariant::TiledP1 || v == ConvVariant::TiledP2 || v == ConvVariant::TiledP4;
}

TileConfig tile_config(const rt::DeviceInfo& d, uint32_t px) {
  const auto& l = d.limits;
  TileConfig t;
  t.px = std::clamp<uint32_t>(px, 1, 4);
  t.tw = std::clamp<uint32_t>(d.subgroup_size ? d.subgroup_size : 32, 4, 64);
  t.tw = std::min(t.tw, std::max<uint32_t>(l.max_workgroup_size[0], 1));
  const uint32_t lanes = std::clamp<uint32_t>(l.max_workgroup_invocations, t.tw, 256);
  t.th = std::max<uint32_t>(1, std::min(lanes / t.tw, std::max<uint32_t>(l.max_workgroup_size[1], 1)));
  while (t.shared_bytes() > l.max_shared_memory && (t.th > 1 || t.px > 1 || t.tw > 4)) {
    if (t.th > 1)
      t.th /= 2;
    else if (t.px > 1)
      t.px /= 2;
    else
      t.tw /= 2;
  }
  return t;
}

namespace {
// Lanes of the flattened variants: pixel rows and output texel planes per lane.
int conv_rows(ConvVariant v) {
  return v == ConvVariant::Flat8x3c4 || v == ConvVariant::Flat8x3c4In1 || v == ConvVariant::Flat8x3c4Ssbo ? 3
         : v == ConvVariant::Flat8x2c4                                                                    ? 2
                                                                                                          : 1;
}
bool conv_ssbo_out(ConvVariant v) {
  return v == ConvVariant::Flat8x3c4Ssbo || v == ConvVariant::Flat8x3c4In1 || conv_is_tiled(v);
}
int conv_planes(ConvVariant v) {
  return v == ConvVariant::Row8 || v == ConvVariant::Flat8x1 || conv_is_tiled(v) ? 2 : 1;
}
}  // namespace

ConvVariant choose_conv(int cin, int /*cin4*/, int /*cout4*/, int /*w*/, int /*h*/, bool ssbo_ok) {
  // The fastest variant for every layer shape of the UNet measured on lavapipe (docs/vknet.md).
  // ssbo_ok: an output plane fits in a storage-buffer binding (larger outputs are written in
  // several dispatches of whole planes, see record_conv).
  if (!ssbo_ok) return ConvVariant::Flat8x3c4;
  return cin == 1 ? ConvVariant::Flat8x3c4In1 : ConvVariant::Flat8x3c4Ssbo;
}

Kernels::Kernels(const rt::Context& ctx, bool fp16_storage)
    : conv_lanes(ctx.info().is_cpu() ? std::max<uint32_t>(ctx.info().subgroup_size, 1) : 64),
      max_storage_range(ctx.info().limits.max_storage_buffer_range),
      storage_align(std::max<uint64_t>(ctx.info().limits.min_storage_offset_alignment, 16)),
      ctx_(&ctx) {
  for (uint32_t i = 0; i < 3; ++i) tile[i] = tile_config(ctx.info(), 1u << i);
  fp16 = fp16_storage;
}

const rt::Kernel& Kernels::conv(ConvVariant v) const {
  const int i = static_cast<int>(v);
  if (i < 0 || i >= kConvVariants)
    fail(ErrorKind::Internal, "Kernels::conv: no variant " + std::to_string(i));
  if (!conv_[i]) {
    const std::span<const uint32_t> code[kConvVariants] = {
        shaders::conv3x3(),       shaders::conv3x3_r1(),     shaders::conv3x3_r2c4(),
        shaders::conv3x3_r3c4(),  shaders::conv3x3_r3c4i1(), shaders::conv3x3_r3c4s(),
        shaders::conv3x3_tiled(), shaders::conv3x3_tiled(),  shaders::conv3x3_tiled()};
    const std::span<const uint32_t> code16[kConvVariants] = {{},
                                                             {},
                                                             {},
                                                             {},
                                                             shaders::conv3x3_r3c4i1_h(),
                                                             shaders::conv3x3_r3c4s_h(),
                                                             shaders::conv3x3_tiled_h(),
                                                             shaders::conv3x3_tiled_h(),
                                                             shaders::conv3x3_tiled_h()};
    if (fp16 && code16[i].empty())
      fail(ErrorKind::Usage, std::string("Kernels::conv: ") + conv_variant_name(v) +
                                 " writes through image stores and has no fp16 form");
    rt::KernelDesc desc{conv_variant_name(v),
                        {kTex, kTex, kTex, conv_ssbo_out(v) ? kBuf : kImg},
                        sizeof(ConvPush),
                        {conv_lanes, 1, 1},
                        {}};
    if (conv_is_tiled(v)) {
      const TileConfig& t = tile[i - static_cast<int>(ConvVariant::TiledP1)];
      desc.local_size = {t.tw, t.th, 1};
      desc.spec = {rt::SpecConstant::i32(3, static_cast<int32_t>(t.px))};
    }
    conv_[i].emplace(*ctx_, fp16 ? code16[i] : code[i], std::move(desc));
  }
  return *conv_[i];
}

const rt::Kernel& Kernels::pool(int path) const {
  if (!pool_[path])
    pool_[path].emplace(
        *ctx_,
        fp16   ? shaders::avgpool2_s_h()
        : path ? shaders::avgpool2_s()
               : shaders::avgpool2(),
        rt::KernelDesc{"avgpool2", {kTex, path ? kBuf : kImg}, sizeof(PoolPush), {conv_lanes, 1, 1}, {}});
  return *pool_[path];
}

const rt::Kernel& Kernels::upcat(int path) const {
  if (!upcat_[path])
    upcat_[path].emplace(
        *ctx_,
        fp16   ? shaders::upcat_s_h()
        : path ? shaders::upcat_s()
               : shaders::upcat(),
        rt::KernelDesc{"upcat", {kTex, kTex, path ? kBuf : kImg}, sizeof(UpcatPush), {conv_lanes, 1, 1}, {}});
  return *upcat_[path];
}

const rt::Kernel& Kernels::input(int path) const {
  if (!input_[path])
    input_[path].emplace(
        *ctx_,
        fp16   ? shaders::pack_input_s_h()
        : path ? shaders::pack_input_s()
               : shaders::pack_input(),
        rt::KernelDesc{"pack_input", {kBuf, path ? kBuf : kImg}, sizeof(InputPush), {kLinear, 1, 1}, {}});
  return *input_[path];
}

const rt::Kernel& Kernels::heads() const {
  if (!heads_)
    heads_.emplace(
        *ctx_, shaders::heads_out(),
        rt::KernelDesc{"heads_out", {kTex, kTex, kTex, kBuf}, sizeof(HeadsPush), {kLinear, 1, 1}, {}});
  return *heads_;
}

DevTensor make_tensor(const rt::Context& ctx, const rt::Buffer& arena, uint64_t offset, int c4, int w, int h,
                      bool fp16) {
  DevTensor t;
  t.w = w;
  t.h = h;
  t.c4 = c4;
  t.texel_bytes = fp16 ? 8 : 16;
  const uint64_t bytes = tensor_bytes(c4, w, h, t.texel_bytes);
  const VkFormat f = fp16 ? VK_FORMAT_R16G16B16A16_SFLOAT : VK_FORMAT_R32G32B32A32_SFLOAT;
  t.read = rt::TexelView(ctx, arena, offset, bytes, f);
  t.write = rt::TexelView(ctx, arena, offset, bytes, f);  // (fp16: only its range() is bound)
  return t;
}

void record_conv(rt::CommandList& cl, const Kernels& k, const DevTensor& in, const DevTensor& out,
                 const ConvParams& p, const std::string& label) {
  if (in.w != out.w || in.h != out.h || in.c4 != p.cin4 || out.c4 != p.cout4)
    fail(ErrorKind::Internal, "record_conv " + label + ": tensor shapes do not match the layer");
  // Output planes per storage-buffer binding (whole channel blocks; at least 2 planes, else the
  // image-store variant).
  const auto fit = static_cast<uint64_t>(planes_per_binding(k, out));
  const ConvVariant v =
      p.variant == ConvVariant::Auto ? choose_conv(p.cin, p.cin4, p.cout4, in.w, in.h, fit >= 2) : p.variant;
  const int planes_per_block = conv_planes(v);
  if (conv_ssbo_out(v) && fit < static_cast<uint64_t>(planes_per_block))
    fail(ErrorKind::Usage, "record_conv " + label + ": an output plane is too large for " +
                               conv_variant_name(v) + " (maxStorageBufferRange " +
                               std::to_string(k.max_storage_range) + " bytes)");
  if (v == ConvVariant::Flat8x3c4In1 && (p.cin != 1 || p.cin4 != 1))
    fail(ErrorKind::Usage, "record_conv " + label + ": " + conv_variant_name(v) +
                               " needs one input channel, not " + std::to_string(p.cin));
  const int cblocks = (p.cout4 + planes_per_block - 1) / planes_per_block;
  // Channel blocks per dispatch: all, or as many whole blocks as one storage binding holds.
  const int chunk =
      conv_ssbo_out(v) ? std::min<int>(cblocks, static_cast<int>(fit / planes_per_block)) : cblocks;
  for (int cb0 = 0; cb0 < cblocks; cb0 += chunk) {
    const int ncb = std::min(chunk, cblocks - cb0);
    // Workgroup order of conv3x3_rows.glsl: the channel block varies fastest (one tile of all
    // blocks), so consecutive workgroups reuse the same input pixels from the cache. Measured
    // on lavapipe (1 thread, GFLOP per CPU second, conv3x3_r1): 1 block per tile (every pixel
    // block of a channel block before the next) 26.6 / 27.7 / 29.6 / 31.4 for 64:64 at 512x128,
    // 192:64 at 512x128, 256:256 at 128x128, 512:512 at 64x64; 4 blocks 27.7 / 31.3 / 32.4 /
    // 33.2; all blocks 27.7 / 31.8 / 32.7 / 34.1.
    ConvPush push{in.w, in.h, p.cin4, p.cout4, kSlackTexels, kSlackTexels, p.relu_bn ? 1 : 0,
                  ncb,  cb0,  ncb,    0};
    rt::Arg out_arg = Arg::out(out.write);
    if (conv_ssbo_out(v)) {
      const int plane0 = cb0 * planes_per_block, planes = std::min(ncb * planes_per_block, p.cout4 - plane0);
      out_arg = Arg::out(plane_range(k, out, plane0, planes, &push.out_base));
      push.out_plane0 = plane0;
    }
    std::array<uint32_t, 3> groups{};
    if (conv_is_tiled(v)) {
      // One workgroup per (tw * px) x th tile of the padded output and 8-channel block.
      const TileConfig& t = k.tile[static_cast<int>(v) - static_cast<int>(ConvVariant::TiledP1)];
      groups = {(u(in.w + 2) + t.tw * t.px - 1) / (t.tw * t.px), (u(in.h + 2) + t.th - 1) / t.th, u(ncb)};
    } else if (v == ConvVariant::Row8) {
      const uint32_t lanes_x = u((in.w + 2 + kConvPixels - 1) / kConvPixels);
      groups = {(lanes_x + k.conv_lanes - 1) / k.conv_lanes, u(in.h + 2), u(cblocks)};
    } else {
      // Lanes over the interior 8-pixel blocks x row groups, flattened (linear_index()); whole
      // workgroups per channel block (the shader's tile order counts in workgroups).
      const int rows = conv_rows(v), lsx = static_cast<int>(k.conv_lanes);
      const int lanes = (in.w + kConvPixels - 1) / kConvPixels * ((in.h + rows - 1) / rows);
      groups = linear_groups(k.conv(v), (lanes + lsx - 1) / lsx * lsx * ncb);
    }
    cl.dispatch(k.conv(v), {Arg::in(in.read), Arg::in(*p.weights), Arg::in(*p.epilogue), out_arg}, push,
                groups, label);
  }
}

void record_pool(rt::CommandList& cl, const Kernels& k, const DevTensor& in, const DevTensor& out,
                 const std::string& label) {
  if (out.w != in.w / 2 || out.h != in.h / 2 || in.c4 != out.c4)
    fail(ErrorKind::Internal, "record_pool " + label + ": bad shapes");
  const PoolPush push{in.w, in.h, out.w, out.h, out.c4, kSlackTexels, kSlackTexels};
  const int o = k.out_path(out.write.bytes());
  cl.dispatch(k.pool(o), {Arg::in(in.read), o ? Arg::out(out.range()) : Arg::out(out.write)}, push,
              plane_groups(k.pool(o), out.w, out.h, out.c4), label);
}

void record_upcat(rt::CommandList& cl, const Kernels& k, const DevTensor& dec, const DevTensor& skip,
                  const DevTensor& out, const UpcatGeometry& g, const std::string& label) {
  if (out.w != skip.w || out.h != skip.h || out.c4 != dec.c4 + skip.c4)
    fail(ErrorKind::Internal, "record_upcat " + label + ": bad shapes");
  UpcatPush push{dec.w,        dec.h,        skip.w,       skip.h, dec.c4,    skip.c4,
                 kSlackTexels, kSlackTexels, kSlackTexels, 0,      g.wi_full, g.hi_full,
                 g.wo_full,    g.ho_full,    g.xi0,        g.yi0,  g.xo0,     g.yo0};
  // Storage-buffer output in chunks of whole planes (image stores when not even one fits).
  const int fit = planes_per_binding(k, out);
  const int chunk = fit > 0 ? std::min(fit, out.c4) : out.c4;
  for (int c0 = 0; c0 < out.c4; c0 += chunk) {
    const int planes = std::min(chunk, out.c4 - c0);
    push.c_first = c0;
    rt::Arg out_arg = Arg::out(out.write);
    if (fit > 0) out_arg = Arg::out(plane_range(k, out, c0, planes, &push.out_base));
    const rt::Kernel& kern = k.upcat(fit > 0 ? 1 : 0);
    cl.dispatch(kern, {Arg::in(dec.read), Arg::in(skip.read), out_arg}, push,
                plane_groups(kern, out.w, out.h, planes), label);
  }
}

void record_input(rt::CommandList& cl, const Kernels& k, const rt::Buffer& image, const DevTensor& out) {
  const InputPush push{out.w, out.h, kSlackTexels};
  const int o = k.out_path(out.write.bytes());
  cl.dispatch(k.input(o), {Arg::in(image), o ? Arg::out(out.range()) : Arg::out(out.write)}, push,
              linear_groups(k.input(o), plane(out.w, out.h)), "input");
}

void record_heads(rt::CommandList& cl, const Kernels& k, const DevTensor& df, const DevTensor& af,
                  const rt::TexelView& weights, const rt::Buffer& out, float r) {
  const HeadsPush push{df.w, df.h, df.c4, kSlackTexels, kSlackTexels, r};
  cl.dispatch(k.heads(), {Arg::in(df.read), Arg::in(af.read), Arg::in(weights), Arg::out(out)}, push,
              linear_groups(k.heads(), df.w * df.h), "heads.1x1+transforms");
}

}  // namespace dlsd::vknet
