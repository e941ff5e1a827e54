#include "dlsd/eval/vp_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numbers>
#include <string>

#include "dlsd/error.hpp"
#include "dlsd/eval/assignment.hpp"

namespace dlsd::eval {

void validate(const Intrinsics& K) {
  if (!(K.f > 0 && std::isfinite(K.f)) || !std::isfinite(K.px) || !std::isfinite(K.py))
    fail(ErrorKind::Usage,
         "Intrinsics: focal must be > 0 and all values finite (f " + std::to_string(K.f) + ")");
}

Vec3 vp_from_direction(const Vec3& d, const Intrinsics& K) {
  return {K.f * d.x() + K.px * d.z(), -K.f * d.y() + K.py * d.z(), d.z()};
}

Vec3 direction_from_vp(const Vec3& vp_in, const Intrinsics& K) {
  Vec3 vp = vp_in;
  if (std::abs(vp.z()) > 1e-5) vp /= vp.z();
  Vec3 d((vp.x() - K.px * vp.z()) / K.f, -(vp.y() - K.py * vp.z()) / K.f, vp.z());
  return d / d.norm();
}

std::vector<double> vp_errors(const std::vector<Vec3>& pred_vps, const std::vector<Vec3>& gt_dirs,
                              const Intrinsics& K, double clip_deg) {
  validate(K);
  std::vector<double> err(gt_dirs.size(), clip_deg);
  if (pred_vps.empty() || gt_dirs.empty()) return err;
  Eigen::MatrixXd negcos(Eigen::Index(pred_vps.size()), Eigen::Index(gt_dirs.size()));
  std::vector<Vec3> pd;
  for (const Vec3& v : pred_vps) {
    if (!v.allFinite()) fail(ErrorKind::Input, "vp_errors: a predicted VP has non-finite coordinates");
    pd.push_back(direction_from_vp(v, K));
  }
  for (std::size_t i = 0; i < pd.size(); ++i)
    for (std::size_t j = 0; j < gt_dirs.size(); ++j)
      negcos(Eigen::Index(i), Eigen::Index(j)) = -std::min(1.0, std::abs(pd[i].dot(gt_dirs[j].normalized())));
  for (auto [i, j] : linear_sum_assignment(negcos)) {
    const double deg = std::acos(-negcos(i, j)) * 180.0 / std::numbers::pi;
    err[std::size_t(j)] = std::min(deg, clip_deg);
  }
  return err;
}

std::vector<double> vp_recall_curve(const std::vector<double>& errors_deg) {
  std::vector<double> r;
  for (int k = 0; k <= 20; ++k) {
    const double t = 0.5 * k;
    const auto n = std::count_if(errors_deg.begin(), errors_deg.end(), [&](double e) { return e < t; });
    r.push_back(errors_deg.empty() ? 0.0 : double(n) / double(errors_deg.size()));
  }
  return r;
}

double vp_auc(const std::vector<double>& errors_deg) {
  double auc = 0;
  for (double r : vp_recall_curve(errors_deg)) auc += r * 0.5;
  return auc / 10.0;
}

double vp_median(std::vector<double> e) {
  if (e.empty()) return 0;
  const std::size_t h = e.size() / 2;
  std::nth_element(e.begin(), e.begin() + std::ptrdiff_t(h), e.end());
  if (e.size() % 2) return e[h];
  return 0.5 * (e[h] + *std::max_element(e.begin(), e.begin() + std::ptrdiff_t(h)));
}

double line_vp_distance(const Segment& s, const Vec3& vp) {
  const Point2 m = s.mid();
  const Vec3 l = Vec3(m.x, m.y, 1.0).cross(vp);
  const double n = std::hypot(l.x(), l.y());
  if (!(n > 0)) return 0.0;  // the VP coincides with the midpoint: every line through it fits
  return std::abs(l.dot(Vec3(s.x1, s.y1, 1.0))) / n;
}

std::vector<double> vp_consistency(const Segments& gt_lines, const std::vector<int>& labels,
                                   const std::vector<Vec3>& pred_vps, const std::vector<double>& tolerances) {
  if (labels.size() != gt_lines.size())
    fail(ErrorKind::Usage, "vp_consistency: " + std::to_string(labels.size()) + " labels for " +
                               std::to_string(gt_lines.size()) + " lines");
  std::vector<double> score(tolerances.size(), 0.0);
  std::map<int, std::vector<std::size_t>> clusters;
  for (std::size_t i = 0; i < labels.size(); ++i)
    if (labels[i] >= 1) clusters[labels[i]].push_back(i);
  std::size_t n_lab = 0;
  for (auto& [c, v] : clusters) n_lab += v.size();
  if (n_lab == 0 || pred_vps.empty()) return score;
  std::vector<std::vector<std::size_t>> cl;
  for (auto& [c, v] : clusters) cl.push_back(v);
  // dist[c][v][k]: distance of the k-th line of cluster c to VP v.
  Eigen::MatrixXd mean(Eigen::Index(cl.size()), Eigen::Index(pred_vps.size()));
  std::vector<std::vector<std::vector<double>>> dist(cl.size());
  for (std::size_t c = 0; c < cl.size(); ++c) {
    dist[c].resize(pred_vps.size());
    for (std::size_t v = 0; v < pred_vps.size(); ++v) {
      double s = 0;
      for (std::size_t i : cl[c]) {
        const double d = line_vp_distance(gt_lines[i], pred_vps[v]);
        dist[c][v].push_back(d);
        s += d;
      }
      mean(Eigen::Index(c), Eigen::Index(v)) = s / double(cl[c].size());
    }
  }
  if (!mean.allFinite()) fail(ErrorKind::Input, "vp_consistency: non-finite line-VP distances (bad VP?)");
  for (auto [c, v] : linear_sum_assignment(mean))
    for (std::size_t t = 0; t < tolerances.size(); ++t)
      for (double d : dist[std::size_t(c)][std::size_t(v)]) score[t] += d < tolerances[t] ? 1.0 : 0.0;
  for (double& s : score) s /= double(n_lab);
  return score;
}

}  // namespace dlsd::eval
