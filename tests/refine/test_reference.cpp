#include <filesystem>
// Oracle: DeepLSD's own refinement outputs in ../shared/data/refine-reference (README there).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>

#include "dlsd/io/pfm.hpp"
#include "dlsd/refine/refine.hpp"
#include "ref_data.hpp"

namespace dlsd::refine {
namespace {

using test::ref_dir;

struct Case {
  Image<float> df, af;
  Segments in, truth;
  std::vector<double> ori;
  std::vector<std::vector<double>> spread;  // per row: novp vp novp_df4 vp_df4
};

Case load(const std::string& name) {
  const std::string d = ref_dir(name);
  Case c;
  c.df = io::read_pfm(d + "/df.pfm");
  c.af = io::read_pfm(d + "/af.pfm");
  c.in = test::read_segs(d + "/lines_in.txt");
  c.truth = test::read_segs(d + "/lines_true.txt");
  c.ori = test::read_col(d + "/ori_in.txt");
  c.spread = test::read_rows(d + "/output_spread.txt");
  return c;
}

class Reference : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    DLSD_REQUIRE_SHARED_DATA();
    if (!std::filesystem::is_directory(ref_dir(GetParam()))) GTEST_SKIP() << "refine-reference absent";
    c_ = load(GetParam());
    ASSERT_EQ(c_.in.size(), c_.ori.size());
    ASSERT_EQ(c_.in.size(), c_.spread.size());
  }
  // Compares `got` with the reference file row by row; returns the number of rows whose spread
  // (column col) is < 0.01 px and that differ by more than tol; prints a summary.
  int compare(const Segments& got, const std::string& file, std::size_t col, double tol, int* stable) {
    const Segments want = test::read_segs(ref_dir(GetParam()) + "/" + file);
    EXPECT_EQ(got.size(), want.size());
    int bad = 0, n_stable = 0, all_close = 0;
    double worst = 0;
    for (std::size_t i = 0; i < want.size() && i < got.size(); ++i) {
      const double d = test::seg_diff(got[i], want[i]);
      all_close += d <= tol;
      if (c_.spread[i].at(col) >= 0.01) continue;
      ++n_stable;
      worst = std::max(worst, d);
      if (d > tol) ++bad;
    }
    std::printf("%s %s: %d/%d stable rows within %.3g px (worst %.3g px); all rows within: %d/%zu\n",
                GetParam(), file.c_str(), n_stable - bad, n_stable, tol, worst, all_close, want.size());
    *stable = n_stable;
    return bad;
  }
  Case c_;
};

TEST_P(Reference, OrientationsEqualOriIn) {
  const std::vector<double> ori = line_orientations(c_.af.view(), c_.in);
  for (std::size_t i = 0; i < ori.size(); ++i) EXPECT_NEAR(ori[i], c_.ori[i], 1e-12) << "row " << i;
}

TEST_P(Reference, NoVpMatchesLineByLine) {
  for (bool df4 : {false, true})
    for (LineSolver solver : {LineSolver::Builtin, LineSolver::Ceres}) {
      Options o = df4 ? Options::deeplsd_optimize() : Options::line_refiner();
      o.use_vps = false;
      o.solver = solver;
      Initial init;
      init.orientations = c_.ori;
      const Result r = refine(c_.df.view(), c_.af.view(), c_.in, o, init);
      int stable = 0;
      EXPECT_EQ(
          compare(r.lines, df4 ? "lines_out_novp_df4.txt" : "lines_out_novp.txt", df4 ? 2 : 0, 0.01, &stable),
          0);
    }
}

TEST_P(Reference, InjectedVpsMatchVpPath) {
  const std::string d = ref_dir(GetParam());
  for (bool df4 : {false, true}) {
    Options o = df4 ? Options::deeplsd_optimize() : Options::line_refiner();
    o.reference_vp_weights = true;
    Initial init;
    init.orientations = c_.ori;
    init.vps = test::read_vps(d + "/vps_initial.txt");
    init.assignment = test::read_labels(d + "/vp_labels_initial.txt");
    const Result r = refine(c_.df.view(), c_.af.view(), c_.in, o, init);
    int stable = 0;
    const int bad =
        compare(r.lines, df4 ? "lines_out_vp_df4.txt" : "lines_out_vp.txt", df4 ? 3 : 1, 0.01, &stable);
    EXPECT_LE(bad, stable / 50) << "more than 2 % of the well-conditioned rows differ";  // observed: 0
    const std::vector<int> lab = test::read_labels(d + (df4 ? "/vp_labels_df4.txt" : "/vp_labels.txt"));
    int same = 0;
    for (std::size_t i = 0; i < lab.size(); ++i) same += lab[i] == r.assignment[i];
    const std::vector<Vp> want = test::read_vps(d + (df4 ? "/vps_df4.txt" : "/vps.txt"));
    ASSERT_EQ(r.vps.size(), want.size());
    // Angle between the unit 3-vectors (sign-free). VPs with many members are well determined and
    // must agree; a VP with few members moves with the reference's own unstable rows (README:
    // 4 Ceres threads alone move some lines by up to 33 px), so it is only reported.
    double worst = 0, worst_big = 0;
    for (std::size_t k = 0; k < want.size(); ++k) {
      double c = 0;
      for (int q = 0; q < 3; ++q) c += r.vps[k][std::size_t(q)] * want[k][std::size_t(q)];
      const double a = std::acos(std::min(1.0, std::abs(c))) * 180 / M_PI;
      const long members = std::count(lab.begin(), lab.end(), int(k));
      worst = std::max(worst, a);
      if (members >= 30) worst_big = std::max(worst_big, a);
    }
    std::printf(
        "  labels equal: %d/%zu, VPs %zu, worst VP difference %.3g deg, %.3g deg over VPs with >= 30 "
        "members\n",
        same, lab.size(), r.vps.size(), worst, worst_big);
    EXPECT_GE(same, int(lab.size()) * 9 / 10);
    // DF^(1/4) with lambda_vp 0.5 leaves VPs poorly determined (11-30 stable rows, README).
    EXPECT_LT(worst_big, df4 ? 1.0 : 0.05);
  }
}

// With our own VP detection instead of Progressive-X, the VP path ends as close to the true
// segments as the reference's (mean perpendicular distance, docs/refine.md "Tests").
// Both detections are random: the reference's value is one seed, and its seeds 1-5 give
// 0.026-0.028 px on synthetic-manhattan (up to 1.05x the stored one), so ours, averaged over
// seeds 0-4, must stay within that spread, and every seed within 10 %. (Since the search's model
// competition became Progressive-X's, 2026-12-21: 0.0270 px against the stored 0.0266 with
// DF, 0.0703 against 0.0737 with DF^(1/4); before, 0.0256 and 0.0727.)
TEST_P(Reference, OwnVpsAtLeastAsCloseToTheTruthOnSynthetic) {
  if (std::string(GetParam()).rfind("synthetic", 0) != 0)
    GTEST_SKIP() << "true segments only on synthetic cases";
  const std::string d = ref_dir(GetParam());
  for (bool df4 : {false, true}) {
    const Segments ref = test::read_segs(d + (df4 ? "/lines_out_vp_df4.txt" : "/lines_out_vp.txt"));
    double theirs = 0;
    for (std::size_t i = 0; i < c_.truth.size(); ++i)
      theirs += test::perp_dist(ref[i], c_.truth[i]) / double(c_.truth.size());
    double mean = 0;
    constexpr int kSeeds = 5;
    for (int seed = 0; seed < kSeeds; ++seed) {
      Options o = df4 ? Options::deeplsd_optimize() : Options::line_refiner();
      o.vp.seed = std::uint64_t(seed);
      Initial init;
      init.orientations = c_.ori;
      const Result r = refine(c_.df.view(), c_.af.view(), c_.in, o, init);
      double ours = 0;
      for (std::size_t i = 0; i < c_.truth.size(); ++i)
        ours += test::perp_dist(r.lines[i], c_.truth[i]) / double(c_.truth.size());
      mean += ours / kSeeds;
      EXPECT_LE(ours, 1.1 * theirs + 1e-4) << "seed " << seed;
      std::printf("%s df4 %d seed %d: mean perpendicular distance %.4f px, %zu VPs", GetParam(), int(df4),
                  seed, ours, r.vps.size());
      if (std::string(GetParam()) == "synthetic-manhattan") {
        std::printf("; true VP errors");
        for (const Vp& t : test::read_vps(d + "/vps_true.txt")) {
          double best = 180;
          for (const Vp& v : r.vps) best = std::min(best, test::vp_angle_deg(t, v, 500, 319.5, 239.5));
          EXPECT_LT(best, 0.5);
          std::printf(" %.3f", best);
        }
        std::printf(" deg");
      }
      std::printf("\n");
    }
    std::printf("%s df4 %d: ours %.4f px (mean of %d seeds), reference %.4f px\n", GetParam(), int(df4), mean,
                kSeeds, theirs);
    EXPECT_LE(mean, 1.05 * theirs);
  }
}

INSTANTIATE_TEST_SUITE_P(Cases, Reference,
                         ::testing::Values("synthetic-single", "synthetic-manhattan", "real-york-P1020177",
                                           "real-york-P1080045"),
                         [](const auto& p) {
                           std::string s = p.param;
                           for (char& ch : s)
                             if (ch == '-') ch = '_';
                           return s;
                         });

}  // namespace
}  // namespace dlsd::refine
