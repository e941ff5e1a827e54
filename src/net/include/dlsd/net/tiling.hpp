// Tiled inference: an image larger than a memory budget runs as overlapping tiles whose DF/AF
// are stitched into fields equal to the untiled forward's (docs/net.md, "Tiling").
//
// Why tiles match the untiled run:
// - Every layer is local except the bilinear upsampling, whose sample positions depend on the
//   whole image's size at each level when it is not a multiple of 8 (F.interpolate(size=skip),
//   align_corners False, facts 1.2). A tile therefore samples with the whole image's geometry
//   (TileGeometry) rather than its own.
// - Tile origins are multiples of kTileAlign = 32: the three 2x2 poolings see the same cells, and
//   at every level the CPU engine's Winograd 4x4 tiles and sgemm blocks fall on the whole image's
//   grid, so pixels round alike; interior tile edges are multiples of 32 too, so no pooling drops
//   a row there.
// - An output pixel depends on input pixels at most kReceptiveRadius away (worked out per layer
//   in docs/net.md and checked by the tiling tests); each tile keeps only pixels at least
//   kTileMargin >= that from its interior edges, where zero padding and clamping cannot reach.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "dlsd/fields.hpp"
#include "dlsd/image.hpp"

namespace dlsd::net {

class Backend;

// Where a network input lies in the whole image.
struct TileGeometry {
  int full_w = 0, full_h = 0;  // the whole image
  int x0 = 0, y0 = 0;          // the tile's origin in it (multiples of kTileAlign)
  // The part of the tile's output the caller keeps, in tile pixels (keep_w = 0: all of it). A
  // backend may leave the rest of the output unspecified: the CPU engine computes its full-size
  // decoder layers and heads only where the kept part depends on them.
  int keep_x0 = 0, keep_y0 = 0, keep_w = 0, keep_h = 0;
  static TileGeometry whole(int w, int h) { return {w, h, 0, 0}; }
  bool operator==(const TileGeometry&) const = default;
};

// The farthest input pixel (in either axis) that an output pixel depends on: 76 px when every
// level's size is even, up to 83 px with the sampling drift of odd sizes (docs/net.md).
inline constexpr int kReceptiveRadius = 83;
// Grid of tile origins and interior edges, and the context kept around each tile's core: the
// radius rounded up to that grid.
inline constexpr int kTileAlign = 32;
inline constexpr int kTileMargin = 96;

// One output sample of linear interpolation along an axis: local input indices and weights.
struct LinearTap {
  int i0, i1;
  float l0, l1;
};

// PyTorch's align_corners=False rule for resizing `in_full` samples to `out_full`, evaluated for the
// `out_local` outputs from global index out_off on, reading an input that holds `in_local` samples
// from global index in_off on: src = max((g + 0.5) * in_full / out_full - 0.5, 0) for g = out_off + d,
// i0 = min(floor(src), in_full - 1), i1 = min(i0 + 1, in_full - 1), indices then made local and
// clamped to the input held (which only changes samples outside a tile's kept core). With
// in_off = out_off = 0 and local = full it is exactly the untiled rule.
std::vector<LinearTap> linear_taps(int in_local, int out_local, int in_full, int out_full, int in_off,
                                   int out_off);

// The resize of pyramid level `level` + 1 to `level` along one axis of a tile (full = the whole
// image's size at level 0, off = the tile's origin, local = the tile's size at level 0).
std::vector<LinearTap> upsample_taps(int local, int full, int off, int level);

struct Tile {
  int x0, y0, w, h;                      // the network input, in image pixels
  int core_x0, core_y0, core_w, core_h;  // the part of its output that is kept
};
struct TilePlan {
  std::vector<Tile> tiles;  // row-major; one tile = the untiled forward
  int max_w = 0, max_h = 0;
  uint64_t need = 0;  // memory_need of the largest tile
};

// Bytes a backend needs for a forward of a w x h input (Backend::memory_need).
using MemoryNeed = std::function<uint64_t(int w, int h)>;

// The tiling of a width x height image with the fewest network pixels whose largest tile needs
// at most `budget` bytes: the whole image when it fits. Throws Error(Usage) naming the smallest
// budget that works when even one minimal tile does not fit.
TilePlan plan_tiles(int width, int height, uint64_t budget, const MemoryNeed& need);

// Runs `backend` over the plan's tiles and stitches the kept cores (every pixel exactly once).
Fields forward_tiled(Backend& backend, ImageView<const float> image01, const TilePlan& plan);

}  // namespace dlsd::net
