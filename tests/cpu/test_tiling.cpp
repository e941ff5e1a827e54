// Tiled inference (issue 19, dlsd/net/tiling.hpp): the plan covers the image exactly once within
// the budget, the receptive radius it relies on holds, and stitched tiles of the CPU engine and
// the reference equal their untiled forwards on odd sizes and on a real photo.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "dlsd/cpu/backend.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/reference.hpp"
#include "dlsd/net/tiling.hpp"
#include "dlsd/net/weights_io.hpp"
#include "support/test_paths.hpp"

namespace dlsd::test {
namespace {

// Narrow widths keep the naive reference fast; the heads stay 64 wide (facts 1.3).
const net::NetConfig kSmall{{8, 16, 16, 16}, 5.0f};

Image<float> noise_image(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  Image<float> img(w, h);
  // Smooth structure plus noise, so that activations are varied everywhere.
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img(x, y) = 0.5f + 0.3f * std::sin(0.07f * float(x) + 0.05f * float(y)) + 0.2f * (u(rng) - 0.5f);
  return img;
}

double max_diff(const Image<float>& a, const Image<float>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i) m = std::max(m, double(std::abs(a.data()[i] - b.data()[i])));
  return m;
}

// A budget that admits tiles of at most about `side` x `side` pixels for this backend.
uint64_t budget_for(const net::Backend& be, int side) {
  return be.memory_need(side, side);
}

net::TilePlan plan_for(const net::Backend& be, int w, int h, uint64_t budget) {
  return net::plan_tiles(w, h, budget, [&](int tw, int th) { return be.memory_need(tw, th); });
}

TEST(TilePlan, CoversTheImageOnceOnTheGridWithinBudget) {
  auto need = [](int w, int h) { return uint64_t(w) * uint64_t(h); };  // a budget in pixels
  for (auto [W, H, budget] : {std::tuple{1001, 755, 300000},
                              {4000, 3000, 2000000},
                              {333, 999, 90000},
                              {257, 257, 66049},
                              {640, 480, 1 << 30}}) {
    const net::TilePlan p = net::plan_tiles(W, H, uint64_t(budget), need);
    std::vector<int> hits(std::size_t(W) * H, 0);
    for (const auto& t : p.tiles) {
      EXPECT_LE(need(t.w, t.h), uint64_t(budget));
      EXPECT_EQ(t.x0 % net::kTileAlign, 0);
      EXPECT_EQ(t.y0 % net::kTileAlign, 0);
      // An interior tile edge is on the grid and at least the margin away from the kept core.
      if (t.x0 + t.w < W) {
        EXPECT_EQ((t.x0 + t.w) % net::kTileAlign, 0);
      }
      if (t.x0 > 0) {
        EXPECT_GE(t.core_x0 - t.x0, net::kTileMargin);
      }
      if (t.y0 > 0) {
        EXPECT_GE(t.core_y0 - t.y0, net::kTileMargin);
      }
      if (t.x0 + t.w < W) {
        EXPECT_GE(t.x0 + t.w - (t.core_x0 + t.core_w), net::kTileMargin);
      }
      if (t.y0 + t.h < H) {
        EXPECT_GE(t.y0 + t.h - (t.core_y0 + t.core_h), net::kTileMargin);
      }
      for (int y = t.core_y0; y < t.core_y0 + t.core_h; ++y)
        for (int x = t.core_x0; x < t.core_x0 + t.core_w; ++x) ++hits[std::size_t(y) * W + x];
    }
    EXPECT_TRUE(std::all_of(hits.begin(), hits.end(), [](int n) { return n == 1; })) << W << "x" << H;
    if (need(W, H) <= uint64_t(budget)) {
      EXPECT_EQ(p.tiles.size(), 1u);
    }
  }
}

TEST(TilePlan, TooSmallABudgetNamesTheSmallestThatWorks) {
  auto need = [](int w, int h) { return uint64_t(w) * uint64_t(h) * 1000; };
  try {
    net::plan_tiles(2000, 1500, 1000, need);
    FAIL() << "a 1000-byte budget was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Usage);
    const int side = net::kTileAlign + 2 * net::kTileMargin;
    const uint64_t smallest = need(side, side);
    EXPECT_NE(std::string(e.what()).find(std::to_string((smallest + (1 << 20) - 1) >> 20) + " MiB"),
              std::string::npos)
        << e.what();
  }
}

// Oracle for kReceptiveRadius: a change of one input pixel moves no output farther away than
// the radius (in either axis), on an odd size where the upsampling drifts, and does reach
// close to it (the bound is not loose). The network's own reach is measured without Winograd
// (CpuOptions::winograd_min_pixels = 0: the direct kernel or sgemm, whose outputs depend on
// their 3x3 neighbourhood alone). Winograd's transforms mix 6x6 patches, so on AVX-512 CPUs its
// rounding carries a change a few pixels further per layer (108 px on a Zen 4): there the
// outputs beyond the radius may only move by rounding.
TEST(TileGeometry, OutputsDependOnInputsWithinTheReceptiveRadius) {
  const int W = 333, H = 301, px = 170, py = 150;
  Image<float> a = noise_image(W, H, 1), b = a;
  b(px, py) += 0.5f;
  for (std::size_t winograd : {std::size_t(0), cpu::CpuOptions{}.winograd_min_pixels}) {
    auto be = cpu::make_cpu_backend(net::random_weights(kSmall, 5, net::InitKind::Fixture),
                                    {.winograd_min_pixels = winograd});
    const net::Fields fa = be->forward(a.view()), fb = be->forward(b.view());
    int reach = 0;
    double beyond = 0;  // largest change outside the radius
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const double d = std::max(std::abs(fa.df(x, y) - fb.df(x, y)), std::abs(fa.af(x, y) - fb.af(x, y)));
        const int r = std::max(std::abs(x - px), std::abs(y - py));
        if (d > 0) reach = std::max(reach, r);
        if (r > net::kReceptiveRadius) beyond = std::max(beyond, d);
      }
    if (winograd == 0) {
      EXPECT_LE(reach, net::kReceptiveRadius);
      EXPECT_GE(reach, net::kReceptiveRadius - 16);
    }
    EXPECT_LE(beyond, 1e-5) << "winograd_min_pixels " << winograd;
    std::printf(
        "winograd_min_pixels %zu: one pixel moved outputs up to %d px away (radius %d, margin %d), "
        "by at most %.3g beyond the radius\n",
        winograd, reach, net::kReceptiveRadius, net::kTileMargin, beyond);
  }
}

void expect_tiled_equals_untiled(net::Backend& be, const Image<float>& img, int tile_side, double tol_df,
                                 double tol_af) {
  const net::Fields whole = be.forward(img.view());
  const net::TilePlan plan = plan_for(be, img.width(), img.height(), budget_for(be, tile_side));
  ASSERT_GT(plan.tiles.size(), 1u) << img.width() << "x" << img.height();
  const net::Fields tiled = net::forward_tiled(be, img.view(), plan);
  const double ddf = max_diff(whole.df, tiled.df), daf = max_diff(whole.af, tiled.af);
  EXPECT_LE(ddf, tol_df) << img.width() << "x" << img.height();
  EXPECT_LE(daf, tol_af) << img.width() << "x" << img.height();
  std::printf("%s %dx%d in %zu tiles (<= %dx%d): max |dDF| %.3g px, |dAF| %.3g rad\n", be.name().c_str(),
              img.width(), img.height(), plan.tiles.size(), plan.max_w, plan.max_h, ddf, daf);
}

// Sizes that are not multiples of 8 (sampling drift at every level), tiles at every border.
TEST(TiledForward, CpuEngineEqualsUntiledOnOddSizes) {
  auto be = cpu::make_cpu_backend(net::random_weights(kSmall, 3, net::InitKind::Fixture));
  for (auto [w, h] : {std::pair{517, 389}, {1001, 263}, {301, 611}})
    expect_tiled_equals_untiled(*be, noise_image(w, h, unsigned(w)), 320, 1e-4, 1e-4);
}

TEST(TiledForward, ReferenceEqualsUntiled) {
  auto be = net::make_reference_backend(net::random_weights(kSmall, 7, net::InitKind::Fixture));
  // The reference's budget is unlimited; plan with the CPU engine's need instead.
  auto cpu_be = cpu::make_cpu_backend(net::random_weights(kSmall, 7, net::InitKind::Fixture));
  const Image<float> img = noise_image(389, 277, 9);
  const net::Fields whole = be->forward(img.view());
  const net::TilePlan plan = plan_for(*cpu_be, img.width(), img.height(), budget_for(*cpu_be, 300));
  ASSERT_GT(plan.tiles.size(), 1u);
  const net::Fields tiled = net::forward_tiled(*be, img.view(), plan);
  EXPECT_LE(max_diff(whole.df, tiled.df), 1e-4);
  EXPECT_LE(max_diff(whole.af, tiled.af), 1e-4);
}

// Without the whole image's sampling geometry a tile's upsampling drifts on odd sizes: the
// same tiles with each tile treated as an image of its own differ far beyond rounding.
TEST(TiledForward, TilesNeedTheWholeImageGeometry) {
  auto be = cpu::make_cpu_backend(net::random_weights(kSmall, 3, net::InitKind::Fixture));
  const Image<float> img = noise_image(517, 389, 4);  // 517 / 4 = 129: odd at level 2
  const net::Fields whole = be->forward(img.view());
  const net::TilePlan plan = plan_for(*be, img.width(), img.height(), budget_for(*be, 320));
  double worst = 0;
  for (const auto& t : plan.tiles) {
    Image<float> in(t.w, t.h);
    for (int y = 0; y < t.h; ++y)
      for (int x = 0; x < t.w; ++x) in(x, y) = img(t.x0 + x, t.y0 + y);
    const net::Fields f = be->forward(in.view());  // its own geometry
    for (int y = t.core_y0; y < t.core_y0 + t.core_h; ++y)
      for (int x = t.core_x0; x < t.core_x0 + t.core_w; ++x)
        worst = std::max(worst, double(std::abs(f.df(x - t.x0, y - t.y0) - whole.df(x, y))));
  }
  EXPECT_GT(worst, 1e-3) << "tiles on their own geometry already match: the test cannot fail";
}

TEST(TiledForward, CpuEngineOnARealPhoto) {
  DLSD_REQUIRE_SHARED_DATA();
  const auto gray = io::load_gray(shared_data() + "/samples/building.jpg");  // 868 x 600
  Image<float> img(gray.width(), gray.height());
  for (std::size_t i = 0; i < img.size(); ++i) img.data()[i] = float(gray.data()[i]) / 255.f;
  auto be =
      cpu::make_cpu_backend(net::load_weights(source_dir() + "/models/deeplsd.dlsd"));  // the bundled model
  expect_tiled_equals_untiled(*be, img, 448, 1e-4, 1e-4);
}

}  // namespace
}  // namespace dlsd::test
