// Oracle: the reference implementation's own outputs on 8 pairs (../shared/data/eval-reference,
// its README): the same common lines, the same matched pairs and the same values to 1e-9.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>

#include "dlsd/eval/line_metrics.hpp"
#include "dlsd/io/number_rows.hpp"
#include "support/test_paths.hpp"

namespace {

using namespace dlsd;
using namespace dlsd::eval;
namespace fs = std::filesystem;

std::vector<std::vector<double>> read_rows(const fs::path& p) {
  return io::read_number_rows(p.string());
}

Segments to_segments(const std::vector<std::vector<double>>& rows, std::size_t off) {
  Segments s;
  for (const auto& r : rows) s.push_back({r[off], r[off + 1], r[off + 2], r[off + 3]});
  return s;
}

std::map<std::string, double> read_metrics(const fs::path& p) {
  std::ifstream f(p);
  std::map<std::string, double> m;
  std::string k, v;
  while (f >> k >> v) m[k] = v == "nan" ? std::nan("") : std::stod(v);
  return m;
}

// Largest deviations seen, printed at the end (docs/eval.md quotes them).
struct MaxDiff {
  double coord = 0, dist = 0, metric = 0;
};

void check_common(const fs::path& dir, const char* file, const Segments& ours, const std::vector<int>& idx,
                  MaxDiff& md) {
  const auto ref = read_rows(dir / file);
  ASSERT_EQ(ref.size(), ours.size()) << dir << " " << file;
  for (std::size_t i = 0; i < ref.size(); ++i) {
    EXPECT_EQ(int(ref[i][0]), idx[i]) << file << " row " << i;
    const Segment& s = ours[i];
    const double d = std::max({std::abs(s.x1 - ref[i][1]), std::abs(s.y1 - ref[i][2]),
                               std::abs(s.x2 - ref[i][3]), std::abs(s.y2 - ref[i][4])});
    EXPECT_LT(d, 1e-9) << file << " row " << i;
    md.coord = std::max(md.coord, d);
  }
}

void check_matches(const fs::path& dir, LineDistance ld, const PairMetrics& p,
                   const std::map<std::string, double>& m, MaxDiff& md) {
  const std::string name = to_string(ld);
  const DistanceMetrics& dm = p.get(ld);
  const auto ref = read_rows(dir / ("matches_" + name + ".txt"));
  ASSERT_EQ(ref.size(), dm.matches.size()) << dir << " " << name;
  // Matched pairs as a set (tied distances come in arbitrary order in the reference).
  std::map<std::pair<int, int>, double> ref_pairs;
  for (const auto& r : ref) {
    ref_pairs[{int(r[0]), int(r[1])}] = r[4];
    EXPECT_EQ(p.common.index0[std::size_t(r[0])], int(r[2]));
    EXPECT_EQ(p.common.index1[std::size_t(r[1])], int(r[3]));
  }
  for (std::size_t k = 0; k < dm.matches.size(); ++k) {
    const Match& x = dm.matches[k];
    auto it = ref_pairs.find({x.i0, x.i1});
    ASSERT_NE(it, ref_pairs.end()) << dir << " " << name << ": extra match " << x.i0 << "-" << x.i1;
    EXPECT_NEAR(x.distance, it->second, 1e-9) << name << " " << x.i0 << "-" << x.i1;
    EXPECT_NEAR(x.distance, ref[k][4], 1e-9) << name << ": sorted distance " << k;
    md.dist = std::max(md.dist, std::abs(x.distance - it->second));
  }
  EXPECT_EQ(int(dm.matches.size()), int(m.at(name + "_n_matches")));
  for (std::size_t t = 0; t < 5; ++t) {
    const std::string ts = std::to_string(int(kRepThresholds[t]));
    EXPECT_EQ(dm.n_correct[t], int(m.at(name + "_n_correct_t" + ts))) << name << " t" << ts;
    EXPECT_NEAR(dm.rep[t], m.at(name + "_rep_t" + ts), 1e-9) << name << " t" << ts;
    const std::string ks = std::to_string(kLocCounts[t]);
    EXPECT_NEAR(dm.loc[t], m.at(name + "_loc_k" + ks), 1e-9) << name << " k" << ks;
    md.metric = std::max({md.metric, std::abs(dm.rep[t] - m.at(name + "_rep_t" + ts)),
                          std::abs(dm.loc[t] - m.at(name + "_loc_k" + ks))});
  }
}

TEST(EvalReference, AllPairsMatchTheReference) {
  DLSD_REQUIRE_SHARED_DATA();
  const fs::path root = fs::path(test::shared_data()) / "eval-reference";
  if (!fs::is_directory(root)) GTEST_SKIP() << root << " absent";
  int n = 0;
  MaxDiff md;
  for (const char* name :
       {"P1020177", "P1020819", "P1020831", "P1020833", "P1020839", "P1020841", "identity", "shift1px"}) {
    SCOPED_TRACE(name);
    const fs::path dir = root / name;
    const auto h = read_rows(dir / "H.txt");
    ASSERT_EQ(h.size(), 3u);
    Mat3 H;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) H(r, c) = h[std::size_t(r)][std::size_t(c)];
    const Segments l0 = to_segments(read_rows(dir / "lines0.txt"), 0);
    const Segments l1 = to_segments(read_rows(dir / "lines1.txt"), 0);
    const PairMetrics p = evaluate_pair(l0, l1, H, {640, 480});
    const auto m = read_metrics(dir / "metrics.txt");
    EXPECT_EQ(p.n_lines0, int(m.at("n_lines0")));
    EXPECT_EQ(p.n_lines1, int(m.at("n_lines1")));
    EXPECT_DOUBLE_EQ(p.num_lines(), m.at("num_lines"));
    check_common(dir, "common0.txt", p.common.lines0, p.common.index0, md);
    check_common(dir, "common1.txt", p.common.lines1, p.common.index1, md);
    check_matches(dir, LineDistance::Structural, p, m, md);
    check_matches(dir, LineDistance::Orthogonal, p, m, md);
    ++n;
  }
  EXPECT_EQ(n, 8);
  std::printf("max |diff|: common-line coordinates %.3g px, matched distances %.3g px, rep/loc %.3g\n",
              md.coord, md.dist, md.metric);
}

}  // namespace
