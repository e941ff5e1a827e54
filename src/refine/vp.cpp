// Vanishing points: d_VP residual, length-weighted fit, Progressive-X-like multi-model detection.
//
// Key identity (used everywhere below): for a segment of length L, midpoint m and unit line
// l = (p1 x p2) / L (so that l.(x, y, 1) is a signed distance), and a homogeneous VP v,
//   d_VP = (L / 2) |l . v| / |t|,   t = (v_x - v_w m_x, v_y - v_w m_y),
// i.e. half the length times the sine of the angle between the segment and the direction from
// its midpoint to the VP; it holds for finite VPs and for VPs at infinity (v_w = 0) alike.
// With VpOptions::max_angle_deg = A the detection scores max(L / 2, threshold / sin A) times that
// sine instead, so that no segment is an inlier beyond the angle A (vp.hpp).
#include "dlsd/refine/vp.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>
#include <string>

#include "dlsd/error.hpp"

namespace dlsd::refine {
namespace {

struct Prepared {
  Eigen::Vector3d l;  // unit line
  double mx, my, half_len, weight;
  double scale;  // the detection's residual is scale * sin(angle): half_len, or more under an angle cap
};

// Weights (L / L_max)^length_weight; a segment of zero length weighs nothing.
std::vector<Prepared> prepare(const Segments& segs, const std::vector<int>* members, double min_scale = 0,
                              double length_weight = 1) {
  std::vector<Prepared> out;
  double lmax = 0;
  auto add = [&](const Segment& s) {
    const double L = s.length();
    Prepared p{};
    if (L > 0) p.l = Eigen::Vector3d(s.y1 - s.y2, s.x2 - s.x1, s.x1 * s.y2 - s.x2 * s.y1) / L;
    p.mx = 0.5 * (s.x1 + s.x2);
    p.my = 0.5 * (s.y1 + s.y2);
    p.half_len = 0.5 * L;
    p.scale = std::max(p.half_len, min_scale);
    lmax = std::max(lmax, L);
    out.push_back(p);
  };
  if (members)
    for (int j : *members) add(segs[std::size_t(j)]);
  else
    for (const Segment& s : segs) add(s);
  for (Prepared& p : out) p.weight = p.half_len > 0 ? std::pow(2 * p.half_len / lmax, length_weight) : 0.0;
  return out;
}

// Squared detection residual without square roots (the detection's inner loop): d_VP, or the
// angle-capped residual (scale > half_len).
inline double residual2(const Prepared& p, const Eigen::Vector3d& v) {
  const double a = p.l.dot(v);
  const double tx = v[0] - v[2] * p.mx, ty = v[1] - v[2] * p.my;
  const double t2 = tx * tx + ty * ty;
  if (!(t2 > 0)) return p.scale * p.scale;
  return p.scale * p.scale * a * a / t2;
}

Vp canonical(Eigen::Vector3d v) {
  v.normalize();
  const bool flip = std::abs(v[2]) > 1e-12 ? v[2] < 0 : (v[0] != 0 ? v[0] < 0 : v[1] < 0);
  if (flip) v = -v;
  return {v[0], v[1], v[2]};
}

// Smallest eigenvector of sum_j s_j^2 l_j l_j^T.
Eigen::Vector3d weighted_null(const std::vector<Prepared>& ps, const std::vector<double>& scale) {
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (std::size_t j = 0; j < ps.size(); ++j) M += scale[j] * scale[j] * ps[j].l * ps[j].l.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(M);
  return es.eigenvectors().col(0);
}

Eigen::Vector3d fit_prepared(const std::vector<Prepared>& ps) {
  std::vector<double> s(ps.size());
  for (std::size_t j = 0; j < ps.size(); ++j) s[j] = std::sqrt(ps[j].weight);
  Eigen::Vector3d v = weighted_null(ps, s);  // algebraic start: weighted lines through v
  // Reweighting turns |l.v| into d_VP (identity above); a few rounds reach the fixed point.
  for (int it = 0; it < 6; ++it) {
    for (std::size_t j = 0; j < ps.size(); ++j) {
      const double tx = v[0] - v[2] * ps[j].mx, ty = v[1] - v[2] * ps[j].my;
      const double t = std::max(std::hypot(tx, ty), 1e-9);
      s[j] = std::sqrt(ps[j].weight) * ps[j].half_len / t;
    }
    const Eigen::Vector3d nv = weighted_null(ps, s);
    const double change = std::min((nv - v).norm(), (nv + v).norm());
    v = nv;
    if (change < 1e-12) break;
  }
  return v;
}

void check_options(const VpOptions& o) {
  auto bad = [](const std::string& what) { fail(ErrorKind::Usage, "detect_vps: " + what); };
  if (!(o.threshold > 0) || !std::isfinite(o.threshold))
    bad("threshold must be a positive number of pixels, got " + std::to_string(o.threshold));
  if (o.min_support < 2) bad("min_support must be >= 2, got " + std::to_string(o.min_support));
  if (o.max_models < 0) bad("max_models must be >= 0, got " + std::to_string(o.max_models));
  if (o.max_proposals < 1) bad("max_proposals must be >= 1, got " + std::to_string(o.max_proposals));
  if (o.ransac_iterations < 1) bad("ransac_iterations must be >= 1");
  if (!(o.max_angle_deg >= 0 && o.max_angle_deg < 90))
    bad("max_angle_deg must be in [0, 90), got " + std::to_string(o.max_angle_deg));
  if (!(o.confidence > 0 && o.confidence < 1)) bad("confidence must be in (0, 1)");
  if (!(o.length_weight >= 0 && o.length_weight <= 4))
    bad("length_weight must be in [0, 4], got " + std::to_string(o.length_weight));
  if (!(o.label_cost >= 0) || !std::isfinite(o.label_cost))
    bad("label_cost must be a number >= 0, got " + std::to_string(o.label_cost));
}

// Labels by the nearest model under thr2 (squared), -1 otherwise.
std::vector<int> label(const std::vector<Prepared>& ps, const std::vector<Eigen::Vector3d>& models,
                       double thr2) {
  std::vector<int> lab(ps.size(), -1);
  for (std::size_t j = 0; j < ps.size(); ++j) {
    double best = thr2;
    for (std::size_t k = 0; k < models.size(); ++k) {
      const double r2 = residual2(ps[j], models[k]);
      if (r2 < best) best = r2, lab[j] = int(k);
    }
  }
  return lab;
}

std::vector<Prepared> subset(const std::vector<Prepared>& ps, const std::vector<int>& lab, int k) {
  std::vector<Prepared> out;
  for (std::size_t j = 0; j < ps.size(); ++j)
    if (lab[j] == k) out.push_back(ps[j]);
  return out;
}

// The labelling step of compete(): e[j m + k] is segment j's energy under model k (1 = an
// outlier's). Drops models while one's removal raises the energy by less than label_cost (the
// cheapest first), labels each segment with its best remaining model (-1: outlier) and returns
// which models remain.
std::vector<bool> choose_models(const std::vector<double>& e, std::size_t n, std::size_t m, double label_cost,
                                std::vector<int>& lab) {
  std::vector<bool> active(m, true);
  lab.assign(n, -1);
  for (;;) {
    std::vector<double> rise(m, 0.0);  // energy added if the model were removed
    for (std::size_t j = 0; j < n; ++j) {
      double b1 = 1.0, b2 = 1.0;
      int k1 = -1;
      for (std::size_t k = 0; k < m; ++k) {
        if (!active[k]) continue;
        const double v = e[j * m + k];
        if (v < b1)
          b2 = b1, b1 = v, k1 = int(k);
        else if (v < b2)
          b2 = v;
      }
      lab[j] = k1;
      if (k1 >= 0) rise[std::size_t(k1)] += b2 - b1;
    }
    std::size_t drop = m;
    double low = label_cost;
    for (std::size_t k = 0; k < m; ++k)
      if (active[k] && rise[k] < low) low = rise[k], drop = k;
    if (drop == m) return active;
    active[drop] = false;
  }
}

// Model competition after a proposal, as Progressive-X's PEARL step with spatial coherence 0
// (Barath & Matas, ICCV 2019; facts 7.5): a segment costs r^2 / T^2 under a model it is within
// T = 1.5 threshold of (PEARL's truncation, T^2 = (9/4) threshold^2), 1 as an outlier, and every
// model in use costs `label_cost`. The labelling minimises the total; where PEARL runs
// alpha-expansion, the models are removed greedily here (the one whose removal raises the data
// cost least, while that rise is below its label cost). Each model is then refitted on its
// members if that lowers their residual sum, models with fewer than min_support members are
// dropped, and the steps repeat until nothing changes. A proposal that mostly re-explains a
// stronger VP's segments (a "halo") keeps the members it fits better, so the compound model
// changes and the next proposal differs. (Merging halos here, as this search did until
// 2026-12-21, left the compound model as it was, and the same halo was proposed again in every
// remaining round: README "VP search". Halos are merged once, after the search.)
void compete(const std::vector<Prepared>& ps, std::vector<Eigen::Vector3d>& models, double thr2,
             int min_support, double label_cost) {
  const double t2 = 2.25 * thr2;
  const std::size_t n = ps.size();
  for (int it = 0; it < 100 && !models.empty(); ++it) {
    const std::size_t m = models.size();
    std::vector<double> e(n * m);
    for (std::size_t j = 0; j < n; ++j)
      for (std::size_t k = 0; k < m; ++k) e[j * m + k] = std::min(1.0, residual2(ps[j], models[k]) / t2);
    std::vector<int> lab;
    const std::vector<bool> active = choose_models(e, n, m, label_cost, lab);
    std::vector<int> count(m, 0);
    for (int l : lab)
      if (l >= 0) ++count[std::size_t(l)];
    bool changed = false;
    std::vector<Eigen::Vector3d> kept;
    for (std::size_t k = 0; k < m; ++k) {
      if (!active[k] || count[k] < min_support) {
        changed = true;
        continue;
      }
      const std::vector<Prepared> mem = subset(ps, lab, int(k));
      const Eigen::Vector3d v = fit_prepared(mem);
      double before = 0, after = 0;
      for (const Prepared& p : mem)
        before += std::sqrt(residual2(p, models[k])), after += std::sqrt(residual2(p, v));
      const bool better = after < before;
      changed = changed || better;
      kept.push_back(better ? v : models[k]);
    }
    models = std::move(kept);
    if (!changed) break;
  }
}

// After the search: a VP most of whose members are also inliers of a VP with more members is a
// near-duplicate of it (a halo that the competition kept because it fits part of that family
// slightly better) and is removed; the rest are relabelled and refitted. Our addition: callers
// get one VP per direction, and the halos' members go back to their family (Strecha VP set, seed
// 0, eval's settings: the 3 VPs with most members give 1.93 / 2.45 deg for LSD / DeepLSD lines
// with it, 2.41 / 2.87 without; README "VP search").
void merge_duplicates(const std::vector<Prepared>& ps, std::vector<Eigen::Vector3d>& models, double thr2,
                      int min_support) {
  for (int round = 0; round < 3; ++round) {
    std::vector<int> lab = label(ps, models, thr2);
    std::vector<int> count(models.size(), 0);
    for (int l : lab)
      if (l >= 0) ++count[std::size_t(l)];
    for (std::size_t k = 0; k < models.size(); ++k)
      if (count[k] >= 2) models[k] = fit_prepared(subset(ps, lab, int(k)));
    std::vector<bool> keep(models.size(), true);
    for (std::size_t b = 0; b < models.size(); ++b) {
      if (count[b] < min_support) keep[b] = false;
      for (std::size_t a = 0; a < models.size() && keep[b]; ++a) {
        if (a == b || !keep[a] || count[a] < count[b] || (count[a] == count[b] && a > b)) continue;
        int shared = 0;
        for (std::size_t j = 0; j < ps.size(); ++j)
          if (lab[j] == int(b) && residual2(ps[j], models[a]) < thr2) ++shared;
        if (2 * shared > count[b]) keep[b] = false;
      }
    }
    std::vector<Eigen::Vector3d> kept;
    for (std::size_t k = 0; k < models.size(); ++k)
      if (keep[k]) kept.push_back(models[k]);
    const bool changed = kept.size() != models.size();
    models = std::move(kept);
    if (!changed && round > 0) break;
  }
}

}  // namespace

double vp_residual(const Segment& s, const Vp& v) {
  const double mx = 0.5 * (s.x1 + s.x2), my = 0.5 * (s.y1 + s.y2);
  const double l1 = my * v[2] - v[1], l2 = v[0] - mx * v[2], l3 = mx * v[1] - my * v[0];
  const double n = std::hypot(l1, l2);
  if (!(n > 0)) return 0.5 * s.length();
  return std::abs(s.x1 * l1 + s.y1 * l2 + l3) / n;
}

std::vector<int> assign_vps(const Segments& segs, const std::vector<Vp>& vps, double threshold) {
  std::vector<int> lab(segs.size(), -1);
  for (std::size_t i = 0; i < segs.size(); ++i) {
    double best = threshold;
    for (std::size_t k = 0; k < vps.size(); ++k) {
      const double d = vp_residual(segs[i], vps[k]);
      if (d < best) best = d, lab[i] = int(k);
    }
  }
  return lab;
}

Vp fit_vp(const Segments& segs, const std::vector<int>& members) {
  if (members.size() < 2) fail(ErrorKind::Usage, "fit_vp: needs at least 2 member segments");
  for (int j : members)
    if (j < 0 || std::size_t(j) >= segs.size()) fail(ErrorKind::Usage, "fit_vp: member index out of range");
  return canonical(fit_prepared(prepare(segs, &members)));
}

VpResult detect_vps(const Segments& segs, const VpOptions& opt) {
  check_options(opt);
  const std::size_t n = segs.size();
  VpResult res;
  res.assignment.assign(n, -1);
  if (n < std::size_t(opt.min_support)) return res;
  // The angle cap: a segment shorter than 2 threshold / sin(A) is scored as if it had that length.
  const double min_scale =
      opt.max_angle_deg > 0 ? opt.threshold / std::sin(opt.max_angle_deg * std::numbers::pi / 180) : 0.0;
  const std::vector<Prepared> ps = prepare(segs, nullptr, min_scale, opt.length_weight);
  const double thr2 = opt.threshold * opt.threshold;
  std::mt19937_64 rng(opt.seed);
  std::vector<Eigen::Vector3d> models;
  std::vector<double> cost(n, thr2);  // truncated squared residual to the compound model

  // MSAC gain of v over the compound model, and the number of segments it explains better.
  auto gain = [&](const Eigen::Vector3d& v, int* fresh) {
    double g = 0;
    int cnt = 0;
    for (std::size_t j = 0; j < n; ++j) {
      const double r2 = residual2(ps[j], v);
      if (r2 < cost[j]) g += ps[j].weight * (cost[j] - r2), cnt += (r2 < thr2 && cost[j] >= thr2) ? 1 : 0;
    }
    *fresh = cnt;
    return g;
  };
  const double log_fail = std::log(1 - opt.confidence);
  int fails = 0;
  for (int prop = 0; prop < opt.max_proposals; ++prop) {
    if (opt.max_models > 0 && int(models.size()) >= opt.max_models) break;
    double best = 0;
    int best_fresh = 0;
    Eigen::Vector3d best_v = Eigen::Vector3d::Zero();
    long needed = opt.ransac_iterations;
    for (long it = 0; it < needed; ++it) {
      const std::size_t a = rng() % n, b = rng() % n;
      if (a == b) continue;
      Eigen::Vector3d v = ps[a].l.cross(ps[b].l);
      const double nv = v.norm();
      if (!(nv > 1e-12)) continue;
      v /= nv;
      int fresh;
      const double g = gain(v, &fresh);
      if (g > best) {
        best = g, best_v = v, best_fresh = fresh;
        const double e = double(fresh) / double(n);
        if (e > 0) {
          const double denom = std::log(1 - std::min(e * e, 1 - 1e-12));
          needed = std::min<long>(opt.ransac_iterations, long(std::ceil(log_fail / denom)));
        }
      }
    }
    // Local optimisation: refit on the segments the proposal explains better, while it helps.
    for (int lo = 0; lo < 5 && best > 0; ++lo) {
      std::vector<Prepared> in;
      for (std::size_t j = 0; j < n; ++j)
        if (residual2(ps[j], best_v) < std::min(cost[j], thr2)) in.push_back(ps[j]);
      if (in.size() < 2) break;
      const Eigen::Vector3d v = fit_prepared(in);
      int fresh;
      const double g = gain(v, &fresh);
      if (!(g > best)) break;
      best = g, best_v = v, best_fresh = fresh;
    }
    if (best_fresh < opt.min_support) {  // nothing found that could become a VP
      if (++fails >= 2) break;
      continue;
    }
    fails = 0;
    models.push_back(best_v);
    compete(ps, models, thr2, opt.min_support, opt.label_cost);
    for (std::size_t j = 0; j < n; ++j) {
      cost[j] = thr2;
      for (const auto& m : models) cost[j] = std::min(cost[j], residual2(ps[j], m));
    }
  }
  if (opt.merge_duplicates) merge_duplicates(ps, models, thr2, opt.min_support);
  for (const auto& m : models) res.vps.push_back(canonical(m));
  // The assignment by the detection's own residual (assign_vps's d_VP when there is no cap).
  res.assignment = opt.max_angle_deg > 0 ? label(ps, models, thr2) : assign_vps(segs, res.vps, opt.threshold);
  return res;
}

}  // namespace dlsd::refine
