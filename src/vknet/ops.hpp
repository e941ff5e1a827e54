// The UNet's layers as recorded dispatches (one shader each, shaders/unet/*.comp) and the push
// blocks that mirror the shaders' `layout(push_constant)` structs.
#pragma once

#include <optional>
#include <string>

#include "dlsd/runtime/runtime.hpp"
#include "pack.hpp"

namespace dlsd::vknet {

struct ConvPush {
  int32_t w, h, cin4, cout4, in_base, out_base, relu_bn;
  int32_t cb_tile, cb_first, cb_count, out_plane0;  // conv3x3_rows.glsl only
};
static_assert(sizeof(ConvPush) == 44, "mirrors conv3x3.comp and conv3x3_rows.glsl");
struct PoolPush {
  int32_t wi, hi, wo, ho, c4, in_base, out_base;
};
static_assert(sizeof(PoolPush) == 28, "mirrors avgpool2.comp");
struct UpcatPush {
  int32_t wi, hi, wo, ho, c4_dec, c4_skip, dec_base, skip_base, out_base, c_first;
  int32_t wi_full, hi_full, wo_full, ho_full, xi0, yi0, xo0, yo0;
};
static_assert(sizeof(UpcatPush) == 72, "mirrors upcat_body.glsl");
struct InputPush {
  int32_t w, h, out_base;
};
static_assert(sizeof(InputPush) == 12, "mirrors pack_input.comp");
struct HeadsPush {
  int32_t w, h, c4, df_base, af_base;
  float r;
};
static_assert(sizeof(HeadsPush) == 24, "mirrors heads_out.comp");

// The 3x3 conv shaders (all with the same bindings, push block and weight layout; measured on
// lavapipe in docs/vknet.md):
//   Row8       conv3x3.comp: a lane = 8 padded pixels of one row (border included) x 8 output
//              channels, one workgroup row per image row (the first version, kept to compare).
//   Flat8x1    conv3x3_r1.comp: 8 interior pixels x 8 channels, lanes flattened over the blocks.
//   Flat8x2c4  conv3x3_r2c4.comp: 8 interior pixels x 2 rows x 4 channels, flattened.
//   Flat8x3c4  conv3x3_r3c4.comp: 8 interior pixels x 3 rows x 4 channels, flattened.
//   Flat8x3c4In1 conv3x3_r3c4i1.comp: Flat8x3c4Ssbo for one input channel only (block1.0).
//   Flat8x3c4Ssbo conv3x3_r3c4s.comp: Flat8x3c4 writing its output through a storage buffer
//              instead of imageStore (much cheaper on llvmpipe): the network's choice there.
//   TiledP1, TiledP2, TiledP4 conv3x3_tiled.comp: workgroup-tiled implicit GEMM through shared
//              memory for GPUs, 1, 2 or 4 pixels x 8 channels per lane; the tile's width and
//              height come from the device (tile_config).
// The first four write through the storage texel view (binding 3 = StorageTexelBuffer), the
// others through a storage buffer over the same range (binding 3 = StorageBuffer).
enum class ConvVariant {
  Auto = -1,
  Row8 = 0,
  Flat8x1 = 1,
  Flat8x2c4 = 2,
  Flat8x3c4 = 3,
  Flat8x3c4In1 = 4,
  Flat8x3c4Ssbo = 5,
  TiledP1 = 6,
  TiledP2 = 7,
  TiledP4 = 8
};
inline constexpr int kConvVariants = 9;
const char* conv_variant_name(ConvVariant v);
bool conv_is_tiled(ConvVariant v);

// Workgroup shape of the tiled conv: tw x th lanes, px pixels per lane along x, so a tile is
// (tw * px) x th padded output pixels; staged bytes = ((tw * px + 2) * (th + 2) + 72) * 16.
struct TileConfig {
  uint32_t tw = 0, th = 0, px = 0;
  uint64_t shared_bytes() const { return (uint64_t{tw} * px + 2) * (th + 2) * 16 + 72 * 16; }
};
// The tile for `px` pixels per lane on a device: tw = the subgroup size (clamped to 4..64, so a
// tile row is whole subgroups), th = as many rows as maxComputeWorkGroupInvocations (capped at
// 256 lanes) and maxComputeWorkGroupSize[1] allow, halved until the staged tile fits in
// maxComputeSharedMemorySize; px is lowered when even one row does not fit.
TileConfig tile_config(const rt::DeviceInfo& d, uint32_t px);

// The pipelines. Convolutions use one subgroup-sized workgroup on CPU implementations
// (lavapipe: 8 lanes = one AVX2 vector, issue 4's measured recipe) and 64 lanes elsewhere.
// The pipelines, created on first use (a test or a network needs only a few of the variants,
// and each costs ~20-100 ms of shader compilation on lavapipe). pool, upcat and input: path 0
// writes through the storage texel view, 1 through a storage buffer (faster on llvmpipe; only
// for outputs within maxStorageBufferRange). Not thread-safe (like the backend).
// `fp16`: activations are RGBA16F texels (8 bytes) and every shader writes them through a
// storage buffer (the *_h.comp twins); the image-store paths do not exist then.
struct Kernels {
  explicit Kernels(const rt::Context& ctx, bool fp16 = false);
  const rt::Kernel& conv(ConvVariant v) const;
  const rt::Kernel& pool(int path) const;
  const rt::Kernel& upcat(int path) const;
  const rt::Kernel& input(int path) const;
  const rt::Kernel& heads() const;
  uint32_t conv_lanes = 8;
  TileConfig tile[3];  // of TiledP1, TiledP2, TiledP4
  bool fp16 = false;
  uint64_t texel_bytes() const { return fp16 ? 8 : 16; }
  uint64_t max_storage_range = 0, storage_align = 16;
  // Path of the pool/upcat/input kernel for an output of `bytes`.
  int out_path(uint64_t bytes) const { return bytes <= max_storage_range || fp16 ? 1 : 0; }

 private:
  const rt::Context* ctx_;
  mutable std::optional<rt::Kernel> conv_[kConvVariants], pool_[2], upcat_[2], input_[2], heads_;
};

// The variant a conv of this shape runs with (chosen by measurement, docs/vknet.md).
// `cin` = input channels (packed identity map), `cin4` texel planes; `ssbo_ok`: the output fits
// in a storage-buffer binding.
ConvVariant choose_conv(int cin, int cin4, int cout4, int w, int h, bool ssbo_ok);

// An activation tensor inside the arena: texel views for reading and writing.
struct DevTensor {
  int w = 0, h = 0, c4 = 0;
  uint64_t texel_bytes = 16;  // RGBA32F, or 8 for RGBA16F (fp16 storage)
  rt::TexelView read, write;
  // The same bytes as a storage-buffer range (outputs written without imageStore).
  rt::BufferRange range() const { return {write.buffer(), write.offset(), write.bytes()}; }
};
DevTensor make_tensor(const rt::Context& ctx, const rt::Buffer& arena, uint64_t offset, int c4, int w, int h,
                      bool fp16 = false);

struct ConvParams {
  const rt::TexelView* weights = nullptr;
  const rt::TexelView* epilogue = nullptr;
  int cin4 = 0, cout4 = 0;
  bool relu_bn = true;
  ConvVariant variant = ConvVariant::Auto;
  int cin = 0;  // input channels when they are packed as the identity (0: unknown)
};

void record_conv(rt::CommandList& cl, const Kernels& k, const DevTensor& in, const DevTensor& out,
                 const ConvParams& p, const std::string& label);
void record_pool(rt::CommandList& cl, const Kernels& k, const DevTensor& in, const DevTensor& out,
                 const std::string& label);
// The resize an upcat samples with: the whole image's sizes at the decoder's and the output's
// level and the tile's origins there (dlsd/net/tiling.hpp); untiled, the tensors' own sizes.
struct UpcatGeometry {
  int wi_full, hi_full, wo_full, ho_full, xi0, yi0, xo0, yo0;
  static UpcatGeometry untiled(const DevTensor& dec, const DevTensor& skip) {
    return {dec.w, dec.h, skip.w, skip.h, 0, 0, 0, 0};
  }
  // Output at pyramid `level` (0 = input resolution) of the tile `where`.
  static UpcatGeometry at_level(int level, const net::TileGeometry& where) {
    const int i = level + 1;
    return {where.full_w >> i, where.full_h >> i, where.full_w >> level, where.full_h >> level,
            where.x0 >> i,     where.y0 >> i,     where.x0 >> level,     where.y0 >> level};
  }
};
void record_upcat(rt::CommandList& cl, const Kernels& k, const DevTensor& dec, const DevTensor& skip,
                  const DevTensor& out, const UpcatGeometry& g, const std::string& label);
void record_input(rt::CommandList& cl, const Kernels& k, const rt::Buffer& image, const DevTensor& out);
// `out` holds df (w*h floats) then af.
void record_heads(rt::CommandList& cl, const Kernels& k, const DevTensor& df, const DevTensor& af,
                  const rt::TexelView& weights, const rt::Buffer& out, float r);

}  // namespace dlsd::vknet
