// Synthetic Manhattan scenes (issue 23): every projected box edge passes through the VP of its
// direction, the York Urban files round-trip through load_york_urban, and the VPs estimated
// from the exact lines (or from our LSD's on the rendered image) match the truth.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <numeric>

#include "dlsd/eval/manhattan.hpp"
#include "dlsd/eval/runner.hpp"
#include "dlsd/eval/york_urban.hpp"

namespace dlsd::eval {
namespace {

TEST(EvalManhattan, LinesPassThroughTheirVanishingPoints) {
  for (std::uint64_t seed = 0; seed < 3; ++seed) {
    const ManhattanScene sc = make_manhattan_scene(640, 480, seed);
    ASSERT_EQ(sc.dirs.size(), 3u);
    ASSERT_GT(sc.lines.size(), 30u) << "seed " << seed;
    std::array<int, 3> per{};
    for (std::size_t i = 0; i < sc.lines.size(); ++i) {
      const int k = sc.labels[i] - 1;
      ASSERT_TRUE(k >= 0 && k < 3);
      ++per[std::size_t(k)];
      EXPECT_LT(line_vp_distance(sc.lines[i], vp_from_direction(sc.dirs[std::size_t(k)], sc.K)), 1e-6);
    }
    for (int n : per) EXPECT_GE(n, 5) << "seed " << seed;  // all three directions are seen
    // The image is not flat: the boxes are there.
    const auto [lo, hi] = std::minmax_element(sc.image.data(), sc.image.data() + sc.image.size());
    EXPECT_GT(int(*hi) - int(*lo), 80);
  }
  // Reproducible from the seed.
  const auto a = make_manhattan_scene(200, 150, 3), b = make_manhattan_scene(200, 150, 3);
  EXPECT_TRUE(std::equal(a.image.data(), a.image.data() + a.image.size(), b.image.data()));
}

TEST(EvalManhattan, YorkUrbanLayoutRoundTripsAndLsdFindsTheVps) {
  const auto dir = std::filesystem::temp_directory_path() / ("dlsd_manhattan_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  write_manhattan_set(dir.string(), 4, 10);
  const YorkUrbanSet set = load_york_urban(dir.string());
  ASSERT_EQ(set.images.size(), 4u);
  const VpEstimator est = default_vp_estimator(),
                    est_merged = default_vp_estimator({.merge_duplicates = true});
  if (!est) GTEST_SKIP() << "no refine module";
  for (std::size_t i = 0; i < set.images.size(); ++i) {
    const ManhattanScene sc = make_manhattan_scene(640, 480, 10 + i);
    EXPECT_NEAR(set.K.f, sc.K.f, 1e-9);
    EXPECT_NEAR(set.K.px, sc.K.px, 1e-9);
    EXPECT_EQ(set.images[i].gt_lines.size(), sc.lines.size());
    // From the exact lines: errors of a few hundredths of a degree at most, with the search's
    // models as they are (the default) and with near-duplicates merged (--vp-merge-duplicates).
    const std::vector<Vec3> raw = est(set.images[i].gt_lines), merged = est_merged(set.images[i].gt_lines);
    for (double e : vp_errors(raw, set.images[i].yud_dirs, set.K)) EXPECT_LT(e, 0.05);
    for (double e : vp_errors(merged, set.images[i].yud_dirs, set.K)) EXPECT_LT(e, 0.05);
    EXPECT_LE(merged.size(), raw.size());
  }
  const DetectorRegistry reg;
  if (!reg.has("lsd")) GTEST_SKIP() << "no LSD built";
  const std::vector<NamedDetector> dets{reg.make("lsd")};
  const auto runs = run_vp(set, dets, est, {});
  std::printf("Manhattan (4 scenes, seed 10): LSD VP error %.2f deg, AUC %.3f\n", runs[0].mean_error_deg,
              runs[0].auc);
  EXPECT_LT(runs[0].mean_error_deg, 2.0);
  // The unclipped summary over the 12 GT VPs (3 per scene, so the mean over GT VPs is the mean
  // over scenes): the median of precise VPs, and a mean that counts errors past 10 deg and misses
  // in full, so it is at least the clipped mean, and equal to it when nothing is past 10 deg.
  EXPECT_LT(runs[0].median_error_deg, 1.0);
  EXPECT_LE(runs[0].median_error_deg, runs[0].mean_error_miss90_deg);
  EXPECT_GE(runs[0].mean_error_miss90_deg, runs[0].mean_error_deg - 1e-9);
  if (runs[0].recall.back() == 1.0) {
    EXPECT_NEAR(runs[0].mean_error_miss90_deg, runs[0].mean_error_deg, 1e-9);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dlsd::eval
