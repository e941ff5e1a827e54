// VPs from detected lines on the synthetic Manhattan scenes (issue 23): the README's 10 scenes
// (bench_make_manhattan DIR 10 100, written and read back exactly as `deeplsd eval DIR` reads
// them), `deeplsd eval`'s VP estimator over RANSAC seeds 0, 1, 2, lines of the bundled model's
// default pipeline and of our LSD.
//
// Without the angle cap (refine::VpOptions::max_angle_deg; `deeplsd eval --vp-max-angle`) the
// mean error is 1.02 deg from DeepLSD's lines and 0.53 from LSD's (the intersections of clutter
// take the short edges of the weakest VP, README "VPs"); with a 1 deg cap 0.16 and 0.14. The
// bounds sit between.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <numeric>

#include "dlsd/detector/detector.hpp"
#include "dlsd/eval/detectors.hpp"
#include "dlsd/eval/manhattan.hpp"
#include "dlsd/eval/runner.hpp"
#include "dlsd/eval/york_urban.hpp"
#include "dlsd/io/image_io.hpp"
#include "support/test_paths.hpp"

namespace dlsd::eval {
namespace {

constexpr double kCapDeg = 1.0;  // the cap chosen on these scenes (README "VPs")

// Mean over images and seeds 0..2 of the per-image mean VP error (deg, as deeplsd eval).
double mean_vp_error(const YorkUrbanSet& set, const std::vector<Segments>& lines, double cap) {
  double sum = 0;
  int n = 0;
  for (std::uint64_t seed = 0; seed < 3; ++seed) {
    const VpEstimator est = default_vp_estimator({.max_angle_deg = cap, .seed = seed});
    for (std::size_t i = 0; i < set.images.size(); ++i) {
      const auto e = vp_errors(est(lines[i]), set.images[i].yudplus_dirs, set.K);
      sum += std::accumulate(e.begin(), e.end(), 0.0) / double(e.size());
      ++n;
    }
  }
  return sum / n;
}

TEST(VpManhattanLines, DeepLsdAndLsdLinesFindTheVps) {
  if (!default_vp_estimator()) GTEST_SKIP() << "no refine module";
  const DetectorRegistry reg;
  if (!reg.has("lsd")) GTEST_SKIP() << "no LSD built";
  const auto dir = std::filesystem::temp_directory_path() / ("dlsd_vp_lines_" + std::to_string(::getpid()));
  std::filesystem::remove_all(dir);
  write_manhattan_set(dir.string(), 10, 100);
  const YorkUrbanSet set = load_york_urban(dir.string());
  ASSERT_EQ(set.images.size(), 10u);
  DetectorOptions o;
  o.weights = test::source_dir() + "/models/deeplsd.dlsd";
  o.device = "cpu";
  Detector det(o);
  const NamedDetector lsd = reg.make("lsd");
  std::vector<Segments> ours, theirs;
  for (const auto& im : set.images) {
    const Image<std::uint8_t> img = io::load_gray(im.image_path);
    ours.push_back(det.detect(img.view()).lines);
    theirs.push_back(lsd.detect(img.view(), im.id));
  }
  std::filesystem::remove_all(dir);
  const double deeplsd = mean_vp_error(set, ours, kCapDeg), ref = mean_vp_error(set, theirs, kCapDeg);
  std::printf(
      "Manhattan (10 scenes, seeds 0-2): VP error deeplsd %.2f deg (without the cap %.2f), lsd %.2f (%.2f)\n",
      deeplsd, mean_vp_error(set, ours, 0.0), ref, mean_vp_error(set, theirs, 0.0));
  EXPECT_LT(deeplsd, 0.45);
  EXPECT_LT(ref, 0.35);
}

}  // namespace
}  // namespace dlsd::eval
