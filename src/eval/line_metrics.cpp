#include "dlsd/eval/line_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>

#include "dlsd/error.hpp"
#include "dlsd/eval/assignment.hpp"
#include "dlsd/eval/distances.hpp"

namespace dlsd::eval {

namespace {

constexpr double kHigh = 100000.0;

// Connected components of the bipartite graph rows x cols given by `edges` (union-find);
// components without edges are left out. Edge indices are local to the component.
struct Component {
  std::vector<int> rows, cols;
  std::vector<std::pair<int, int>> edges;
};
std::vector<Component> admissible_components(int na, int nb, const std::vector<std::pair<int, int>>& edges) {
  std::vector<int> parent(std::size_t(na + nb));
  for (std::size_t k = 0; k < parent.size(); ++k) parent[k] = int(k);
  auto find = [&](int x) {
    while (parent[std::size_t(x)] != x)
      x = parent[std::size_t(x)] = parent[std::size_t(parent[std::size_t(x)])];
    return x;
  };
  for (auto [i, j] : edges) parent[std::size_t(find(i))] = find(na + j);
  std::vector<int> comp_of(parent.size(), -1), local(parent.size(), -1);
  std::vector<Component> comps;
  auto node = [&](int x, bool is_row) {
    const int root = find(x);
    if (comp_of[std::size_t(root)] < 0) {
      comp_of[std::size_t(root)] = int(comps.size());
      comps.emplace_back();
    }
    Component& c = comps[std::size_t(comp_of[std::size_t(root)])];
    if (local[std::size_t(x)] < 0) {
      auto& v = is_row ? c.rows : c.cols;
      local[std::size_t(x)] = int(v.size());
      v.push_back(is_row ? x : x - na);
    }
    return std::pair<int, int>{comp_of[std::size_t(root)], local[std::size_t(x)]};
  };
  for (auto [i, j] : edges) {
    const auto [ci, li] = node(i, true);
    const auto [cj, lj] = node(na + j, false);
    (void)cj;
    comps[std::size_t(ci)].edges.emplace_back(li, lj);
  }
  return comps;
}

}  // namespace

const char* to_string(LineDistance d) {
  return d == LineDistance::Structural ? "struct" : "orth";
}

void validate(const MatchOptions& o) {
  auto bad = [](double v, double lo, double hi) { return !(v >= lo && v <= hi); };
  if (bad(o.dist_thresh, 0, 1e4))
    fail(ErrorKind::Usage, "MatchOptions.dist_thresh out of [0, 1e4]: " + std::to_string(o.dist_thresh));
  if (bad(o.angle_thresh_deg, 0, 90))
    fail(ErrorKind::Usage,
         "MatchOptions.angle_thresh_deg out of [0, 90]: " + std::to_string(o.angle_thresh_deg));
  if (bad(o.overlap_thresh, 0, 1))
    fail(ErrorKind::Usage, "MatchOptions.overlap_thresh out of [0, 1]: " + std::to_string(o.overlap_thresh));
  if (bad(o.min_overlap_orth, 0, 1))
    fail(ErrorKind::Usage,
         "MatchOptions.min_overlap_orth out of [0, 1]: " + std::to_string(o.min_overlap_orth));
}

std::vector<Match> match_segments(const Segments& a, const Segments& b, LineDistance dist,
                                  const MatchOptions& opt) {
  validate(opt);
  std::vector<Match> out;
  if (a.empty() || b.empty()) return out;
  // Facts 8.4: entries with D > 5, angle > 30 deg or mean overlap <= 0.5 get HIGH, then the
  // Hungarian assignment. Since HIGH exceeds any sum of admissible distances, the assignment is
  // the minimum-cost matching among the maximum-cardinality matchings of admissible entries, which
  // decomposes over the connected components of the admissible bipartite graph: each component is
  // solved on its own small matrix (same result when the optimum is unique, as on the reference
  // data; memory and time no longer grow with n0 * n1 * n).
  const Matrix d = dist == LineDistance::Structural ? structural_distance(a, b)
                                                    : orthogonal_distance(a, b, opt.min_overlap_orth);
  const double ang_th = opt.angle_thresh_deg * std::numbers::pi / 180.0;
  const int na = int(a.size()), nb = int(b.size());
  std::vector<std::pair<int, int>> edges;
  for (int i = 0; i < na; ++i)
    for (int j = 0; j < nb; ++j)
      if (d(i, j) <= opt.dist_thresh && !(pair_angle(a[std::size_t(i)], b[std::size_t(j)]) > ang_th) &&
          !(pair_symmetric_overlap(a[std::size_t(i)], b[std::size_t(j)]) <= opt.overlap_thresh))
        edges.emplace_back(i, j);
  for (const auto& comp : admissible_components(na, nb, edges)) {
    Matrix m = Matrix::Constant(Eigen::Index(comp.rows.size()), Eigen::Index(comp.cols.size()), kHigh);
    for (const auto& [r, c] : comp.edges) m(r, c) = d(comp.rows[std::size_t(r)], comp.cols[std::size_t(c)]);
    for (auto [r, c] : linear_sum_assignment(m))
      if (m(r, c) < kHigh) out.push_back({comp.rows[std::size_t(r)], comp.cols[std::size_t(c)], m(r, c)});
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const Match& x, const Match& y) { return x.distance < y.distance; });
  return out;
}

DistanceMetrics distance_metrics(const std::vector<Match>& matches, std::size_t n_common0,
                                 std::size_t n_common1) {
  DistanceMetrics m;
  m.matches = matches;
  const double denom = double(std::min(n_common0, n_common1));
  std::vector<double> d;
  for (const Match& x : matches) d.push_back(x.distance);
  std::sort(d.begin(), d.end());
  for (std::size_t t = 0; t < kRepThresholds.size(); ++t) {
    m.n_correct[t] = int(std::count_if(d.begin(), d.end(), [&](double v) { return v <= kRepThresholds[t]; }));
    m.rep[t] = d.empty() ? 0.0 : m.n_correct[t] / denom;
  }
  for (std::size_t k = 0; k < kLocCounts.size(); ++k) {
    const std::size_t n = std::min(d.size(), std::size_t(kLocCounts[k]));
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += d[i];
    m.loc[k] = n == 0 ? std::numeric_limits<double>::quiet_NaN() : s / double(n);
  }
  return m;
}

PairMetrics evaluate_pair(const Segments& lines0, const Segments& lines1, const Mat3& H, ImageSize size0,
                          const MatchOptions& opt) {
  if (size0.width <= 0 || size0.height <= 0)
    fail(ErrorKind::Usage,
         "evaluate_pair: bad image size " + std::to_string(size0.width) + "x" + std::to_string(size0.height));
  for (const Segments* set : {&lines0, &lines1})
    for (std::size_t i = 0; i < set->size(); ++i) {
      const Segment& s = (*set)[i];
      if (!std::isfinite(s.x1) || !std::isfinite(s.y1) || !std::isfinite(s.x2) || !std::isfinite(s.y2))
        fail(ErrorKind::Input, std::string("evaluate_pair: segment ") + std::to_string(i) + " of lines" +
                                   (set == &lines0 ? "0" : "1") + " has non-finite coordinates");
    }
  PairMetrics p;
  p.n_lines0 = int(lines0.size());
  p.n_lines1 = int(lines1.size());
  p.common = common_lines(lines0, lines1, H, size0);
  const std::size_t n0 = p.common.lines0.size(), n1 = p.common.lines1.size();
  p.structural = distance_metrics(
      match_segments(p.common.lines0, p.common.lines1, LineDistance::Structural, opt), n0, n1);
  p.orthogonal = distance_metrics(
      match_segments(p.common.lines0, p.common.lines1, LineDistance::Orthogonal, opt), n0, n1);
  return p;
}

AggregateMetrics aggregate(const std::vector<PairMetrics>& pairs) {
  AggregateMetrics a;
  a.n_pairs = int(pairs.size());
  if (pairs.empty()) return a;
  std::array<int, 2> n_loc{};
  for (const PairMetrics& p : pairs) {
    a.num_lines += p.num_lines();
    for (std::size_t t = 0; t < 5; ++t) {
      a.struct_rep[t] += p.structural.rep[t];
      a.orth_rep[t] += p.orthogonal.rep[t];
    }
    if (!p.structural.matches.empty()) {
      ++n_loc[0];
      for (std::size_t k = 0; k < 5; ++k) a.struct_loc[k] += p.structural.loc[k];
    }
    if (!p.orthogonal.matches.empty()) {
      ++n_loc[1];
      for (std::size_t k = 0; k < 5; ++k) a.orth_loc[k] += p.orthogonal.loc[k];
    }
  }
  const double n = double(pairs.size());
  a.num_lines /= n;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t t = 0; t < 5; ++t) {
    a.struct_rep[t] /= n;
    a.orth_rep[t] /= n;
    a.struct_loc[t] = n_loc[0] ? a.struct_loc[t] / n_loc[0] : nan;
    a.orth_loc[t] = n_loc[1] ? a.orth_loc[t] / n_loc[1] : nan;
  }
  return a;
}

}  // namespace dlsd::eval
