// VP metrics: exact VPs give error 0 / AUC 1 / consistency 1; a known rotation gives the
// expected error; York Urban GT lines agree with their own GT VPs (data README: y flip needed).
#include <gtest/gtest.h>

#include <numbers>

#include "dlsd/error.hpp"
#include "dlsd/eval/vp_metrics.hpp"
#include "dlsd/eval/york_urban.hpp"
#include "support/test_paths.hpp"

namespace {

using namespace dlsd;
using namespace dlsd::eval;

const Intrinsics kK{674.918, 306.551, 250.454};

std::vector<Vec3> rotated_axes(double a) {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(a, Vec3(0.3, 1, 0.2).normalized()).toRotationMatrix();
  return {R.col(0), R.col(1), R.col(2)};
}

TEST(EvalVp, ExactVpsGiveZeroErrorAndFullAuc) {
  const auto gt = rotated_axes(0.4);
  std::vector<Vec3> pred;
  for (auto it = gt.rbegin(); it != gt.rend(); ++it) pred.push_back(vp_from_direction(*it, kK) * -3.0);
  const auto e = vp_errors(pred, gt, kK);
  ASSERT_EQ(e.size(), 3u);
  for (double x : e) EXPECT_NEAR(x, 0, 1e-5);
  EXPECT_DOUBLE_EQ(vp_auc(e), 1.0);  // recall 0 at t = 0, then 1: 20 * 0.5 / 10
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_LT((direction_from_vp(vp_from_direction(gt[i], kK), kK).cross(gt[i])).norm(), 1e-12);
}

TEST(EvalVp, KnownRotationAndMissingVp) {
  const auto gt = rotated_axes(0.1);
  const double a = 1.8 * std::numbers::pi / 180.0;
  // First direction turned by 1.8 degrees; second exact; third missing.
  const Vec3 d0 = Eigen::AngleAxisd(a, gt[2]).toRotationMatrix() * gt[0];
  const auto e = vp_errors({vp_from_direction(d0, kK), vp_from_direction(gt[1], kK)}, gt, kK);
  EXPECT_NEAR(e[0], 1.8, 1e-6);
  EXPECT_NEAR(e[1], 0.0, 1e-5);
  EXPECT_DOUBLE_EQ(e[2], 10.0);
  // recall: t = 0 -> 0, t = 0.5 .. 1.5 -> 1/3 (3 values), t = 2 .. 10 -> 2/3 (17 values).
  EXPECT_NEAR(vp_auc(e), (3 * (1.0 / 3) + 17 * (2.0 / 3)) * 0.5 / 10, 1e-12);
  // A 20 degree error is clipped at 10.
  const Vec3 d20 = Eigen::AngleAxisd(20 * std::numbers::pi / 180, gt[2]).toRotationMatrix() * gt[0];
  EXPECT_DOUBLE_EQ(vp_errors({vp_from_direction(d20, kK)}, {gt[0]}, kK)[0], 10.0);
  // Unclipped (issue 23's summary): 20 degrees stay 20 and the missing VP counts 90.
  EXPECT_NEAR(vp_errors({vp_from_direction(d20, kK)}, {gt[0]}, kK, kVpErrorMissed)[0], 20.0, 1e-6);
  const auto e90 =
      vp_errors({vp_from_direction(d0, kK), vp_from_direction(gt[1], kK)}, gt, kK, kVpErrorMissed);
  EXPECT_NEAR(e90[0], 1.8, 1e-6);
  EXPECT_DOUBLE_EQ(e90[2], 90.0);
  EXPECT_NEAR(vp_median(e90), 1.8, 1e-6);
  EXPECT_THROW(vp_errors({}, gt, Intrinsics{-1, 0, 0}), Error);
}

TEST(EvalVp, MedianOfOddAndEvenCounts) {
  EXPECT_DOUBLE_EQ(vp_median({}), 0.0);
  EXPECT_DOUBLE_EQ(vp_median({3.0}), 3.0);
  EXPECT_DOUBLE_EQ(vp_median({90.0, 0.5, 2.0}), 2.0);
  EXPECT_DOUBLE_EQ(vp_median({90.0, 0.5, 2.0, 1.0}), 1.5);  // the two middle values' mean
}

TEST(EvalVp, ConsistencyOfLinesThroughTheVps) {
  const std::vector<Vec3> vps{
      {1000, 200, 1}, {-300, 250, 1}, {1, 0, 0}};  // last one at infinity (horizontal)
  Segments lines;
  std::vector<int> labels;
  for (int c = 0; c < 3; ++c) {
    for (int k = 0; k < 10; ++k) {
      const Vec3 m(100.0 + 40 * k, 80.0 + 30 * c + 7 * k, 1);
      Vec3 dir = c == 2 ? vps[2] : Vec3(vps[std::size_t(c)] - m);
      dir.z() = 0;
      dir.normalize();
      // Exact lines for k < 5; lines offset by 3 px perpendicular (at their first endpoint) for k >= 5.
      const double off = k < 5 ? 0 : 3;
      const Vec3 p1 = m - 20 * dir, p2 = m + 20 * dir;
      Segment s{p1.x(), p1.y(), p2.x(), p2.y()};
      // Rotate about the midpoint so that the first endpoint is `off` px from the midpoint-VP line.
      const double ang = std::asin(off / 20.0);
      const double ca = std::cos(ang), sa = std::sin(ang);
      auto rot = [&](double x, double y) {
        return Point2{m.x() + ca * (x - m.x()) - sa * (y - m.y()),
                      m.y() + sa * (x - m.x()) + ca * (y - m.y())};
      };
      const Point2 q1 = rot(s.x1, s.y1), q2 = rot(s.x2, s.y2);
      lines.push_back({q1.x, q1.y, q2.x, q2.y});
      labels.push_back(c + 1);
    }
  }
  EXPECT_NEAR(line_vp_distance(lines[0], vps[0]), 0, 1e-9);
  EXPECT_NEAR(line_vp_distance(lines[5], vps[0]), 3, 1e-9);
  // VPs in another order: the Hungarian assignment recovers the clusters.
  const auto s = vp_consistency(lines, labels, {vps[2], vps[0], vps[1]}, {1, 2, 2.9, 3.1, 10});
  EXPECT_NEAR(s[0], 0.5, 1e-12);
  EXPECT_NEAR(s[2], 0.5, 1e-12);
  EXPECT_NEAR(s[3], 1.0, 1e-12);
  EXPECT_NEAR(s[4], 1.0, 1e-12);
  // Unlabelled lines are ignored (29 labelled, 4 + 5 + 5 exact ones); no VP gives 0.
  labels[0] = 0;
  EXPECT_NEAR(vp_consistency(lines, labels, vps, {1})[0], 14.0 / 29.0, 1e-12);
  EXPECT_EQ(vp_consistency(lines, labels, {}, {1})[0], 0.0);
}

TEST(EvalVp, YorkUrbanGtLinesAgreeWithGtVps) {
  DLSD_REQUIRE_SHARED_DATA();
  const std::string root = test::shared_data() + "/yorkurban-val";
  if (!is_york_urban_layout(root)) GTEST_SKIP() << root << " absent";
  const YorkUrbanSet set = load_york_urban(root);
  ASSERT_EQ(set.images.size(), 51u);
  EXPECT_NEAR(set.K.px, 306.551305, 1e-9);
  double mean_c2 = 0, mean_c2_noflip = 0;
  for (const auto& im : set.images) {
    std::vector<Vec3> vps, noflip;
    for (const Vec3& d : im.yud_dirs) {
      vps.push_back(vp_from_direction(d, set.K));
      noflip.push_back(vp_from_direction(Vec3(d.x(), -d.y(), d.z()), set.K));
    }
    for (double e : vp_errors(vps, im.yud_dirs, set.K)) EXPECT_NEAR(e, 0, 1e-4);
    mean_c2 += vp_consistency(im.gt_lines, im.labels, vps, {2})[0];
    mean_c2_noflip += vp_consistency(im.gt_lines, im.labels, noflip, {2})[0];
  }
  mean_c2 /= 51, mean_c2_noflip /= 51;
  std::printf("York Urban GT lines vs GT VPs: consistency@2px %.3f (%.3f without the y flip)\n", mean_c2,
              mean_c2_noflip);
  EXPECT_GT(mean_c2, 0.8);
  EXPECT_LT(mean_c2_noflip, mean_c2 - 0.2);
}

}  // namespace
