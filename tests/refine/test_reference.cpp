#include <filesystem>
// Oracle: DeepLSD's own refinement outputs in ../shared/data/refine-reference (README there).
#include <gtest/gtest.h>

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
  for (bool df4 : {false, true}) {
    Options o = df4 ? Options::deeplsd_optimize() : Options::line_refiner();
    o.use_vps = false;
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
    EXPECT_LE(bad, stable / 20) << "more than 5 % of the well-conditioned rows differ";
    const std::vector<int> lab = test::read_labels(d + (df4 ? "/vp_labels_df4.txt" : "/vp_labels.txt"));
    int same = 0;
    for (std::size_t i = 0; i < lab.size(); ++i) same += lab[i] == r.assignment[i];
    std::printf("  labels equal: %d/%zu, VPs %zu (reference %zu)\n", same, lab.size(), r.vps.size(),
                test::read_vps(d + (df4 ? "/vps_df4.txt" : "/vps.txt")).size());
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
