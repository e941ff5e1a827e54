#include "dlsd/net/tiling.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "dlsd/error.hpp"
#include "dlsd/net/model.hpp"

namespace dlsd::net {

std::vector<LinearTap> linear_taps(int in_local, int out_local, int in_full, int out_full, int in_off,
                                   int out_off) {
  std::vector<LinearTap> taps(static_cast<std::size_t>(out_local));
  const float scale = float(in_full) / float(out_full);
  auto local = [&](int i) { return std::clamp(i - in_off, 0, in_local - 1); };
  for (int d = 0; d < out_local; ++d) {
    const float src = std::max((float(d + out_off) + 0.5f) * scale - 0.5f, 0.0f);
    const int i0 = std::min(int(src), in_full - 1);
    const int i1 = std::min(i0 + 1, in_full - 1);
    const float l1 = src - float(i0);
    taps[std::size_t(d)] = {local(i0), local(i1), 1.0f - l1, l1};
  }
  return taps;
}

std::vector<LinearTap> upsample_taps(int local, int full, int off, int level) {
  return linear_taps(local >> (level + 1), local >> level, full >> (level + 1), full >> level,
                     off >> (level + 1), off >> level);
}

namespace {

// Core boundaries of n cores over `size` pixels: interior ones on the kTileAlign grid.
std::vector<int> core_bounds(int size, int n) {
  std::vector<int> b{0};
  for (int i = 1; i < n; ++i) {
    const int cut = (int(std::lround(double(size) * i / n)) + kTileAlign - 1) / kTileAlign * kTileAlign;
    if (cut > b.back() && cut < size) b.push_back(cut);
  }
  b.push_back(size);
  return b;
}

struct Axis {
  std::vector<int> bounds;
  int max_extent = 0;
  long long total = 0;  // network pixels along the axis, summed over tiles
};

Axis split_axis(int size, int n) {
  Axis a{core_bounds(size, n)};
  for (std::size_t i = 0; i + 1 < a.bounds.size(); ++i) {
    const int lo = std::max(0, a.bounds[i] - kTileMargin);
    const int hi = std::min(size, a.bounds[i + 1] + kTileMargin);
    a.max_extent = std::max(a.max_extent, hi - lo);
    a.total += hi - lo;
  }
  return a;
}

std::string mib(uint64_t bytes) {
  return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB";
}

}  // namespace

TilePlan plan_tiles(int width, int height, uint64_t budget, const MemoryNeed& need) {
  if (width < 8 || height < 8) fail(ErrorKind::Input, "tiling: image smaller than 8x8");
  std::map<std::pair<int, int>, uint64_t> memo;
  auto need_of = [&](int w, int h) {
    auto [it, fresh] = memo.try_emplace({w, h}, 0);
    if (fresh) it->second = need(w, h);
    return it->second;
  };
  const int min_w = std::min(width, kTileAlign + 2 * kTileMargin),
            min_h = std::min(height, kTileAlign + 2 * kTileMargin);
  if (const uint64_t smallest = need_of(min_w, min_h); smallest > budget)
    fail(
        ErrorKind::Usage,
        "a memory limit of " + mib(budget) + " is too small for the network: its smallest tile (" +
            std::to_string(min_w) + "x" + std::to_string(min_h) + " px) needs " +
            (smallest == UINT64_MAX ? "more than the device allows"
                                    : mib(smallest) + "; the smallest limit that works is " + mib(smallest)));
  TilePlan best;
  long long best_cost = -1;
  Axis bx, by;
  // Few tiles are best (least overlap): for each column count, the fewest rows that fit.
  for (int nx = 1; nx <= (width + kTileAlign - 1) / kTileAlign; ++nx) {
    const Axis ax = split_axis(width, nx);
    for (int ny = 1; ny <= (height + kTileAlign - 1) / kTileAlign; ++ny) {
      const Axis ay = split_axis(height, ny);
      const uint64_t n = need_of(ax.max_extent, ay.max_extent);
      if (n > budget) {
        // More rows only help while the tile height still shrinks.
        if (ay.max_extent <= min_h) break;
        continue;
      }
      const long long cost = ax.total * ay.total;
      if (best_cost < 0 || cost < best_cost) {
        best_cost = cost;
        bx = ax;
        by = ay;
        best.need = n;
      }
      break;
    }
    if (best_cost >= 0 && (long long)ax.total * height > best_cost) break;  // columns only add cost now
  }
  if (best_cost < 0) fail(ErrorKind::Internal, "tiling: no plan although the smallest tile fits");
  for (std::size_t j = 0; j + 1 < by.bounds.size(); ++j)
    for (std::size_t i = 0; i + 1 < bx.bounds.size(); ++i) {
      Tile t{};
      t.core_x0 = bx.bounds[i];
      t.core_y0 = by.bounds[j];
      t.core_w = bx.bounds[i + 1] - t.core_x0;
      t.core_h = by.bounds[j + 1] - t.core_y0;
      t.x0 = std::max(0, t.core_x0 - kTileMargin);
      t.y0 = std::max(0, t.core_y0 - kTileMargin);
      t.w = std::min(width, bx.bounds[i + 1] + kTileMargin) - t.x0;
      t.h = std::min(height, by.bounds[j + 1] + kTileMargin) - t.y0;
      best.tiles.push_back(t);
    }
  best.max_w = bx.max_extent;
  best.max_h = by.max_extent;
  return best;
}

Fields forward_tiled(Backend& backend, ImageView<const float> image01, const TilePlan& plan) {
  const int W = image01.width, H = image01.height;
  if (plan.tiles.size() == 1) return backend.forward(image01);
  Fields out{Image<float>(W, H), Image<float>(W, H)};
  Image<float> input;
  for (const Tile& t : plan.tiles) {
    input = Image<float>(t.w, t.h);
    for (int y = 0; y < t.h; ++y)
      std::copy_n(image01.row(t.y0 + y) + t.x0, t.w, input.data() + std::size_t(y) * t.w);
    const Fields f = backend.forward_tile(
        input.view(), {W, H, t.x0, t.y0, t.core_x0 - t.x0, t.core_y0 - t.y0, t.core_w, t.core_h});
    for (int y = 0; y < t.core_h; ++y) {
      const std::size_t src = std::size_t(t.core_y0 - t.y0 + y) * t.w + std::size_t(t.core_x0 - t.x0);
      const std::size_t dst = std::size_t(t.core_y0 + y) * W + std::size_t(t.core_x0);
      std::copy_n(f.df.data() + src, t.core_w, out.df.data() + dst);
      std::copy_n(f.af.data() + src, t.core_w, out.af.data() + dst);
    }
  }
  return out;
}

}  // namespace dlsd::net
