#include "dlsd/eval/homography_est.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <string>

#include "dlsd/error.hpp"

namespace dlsd::eval {
namespace {

Vec3 hom(double x, double y) {
  return {x, y, 1.0};
}

// Line through H b0, H b1, scaled so that l.(x, y, 1) is a signed distance.
bool warped_line(const Mat3& H, const Segment& b, Vec3& l) {
  l = (H * hom(b.x1, b.y1)).cross(H * hom(b.x2, b.y2));
  const double n = std::hypot(l.x(), l.y());
  if (!(n > 0) || !std::isfinite(n)) return false;
  l /= n;
  return true;
}

// Hartley normalisation of a set of points: centroid to 0, mean distance sqrt(2).
Mat3 normaliser(const Segments& s, const std::vector<int>& idx) {
  double cx = 0, cy = 0;
  for (int k : idx)
    cx += s[std::size_t(k)].x1 + s[std::size_t(k)].x2, cy += s[std::size_t(k)].y1 + s[std::size_t(k)].y2;
  const double n = 2.0 * double(idx.size());
  cx /= n, cy /= n;
  double d = 0;
  for (int k : idx) {
    const Segment& l = s[std::size_t(k)];
    d += std::hypot(l.x1 - cx, l.y1 - cy) + std::hypot(l.x2 - cx, l.y2 - cy);
  }
  d /= n;
  const double sc = d > 0 ? std::sqrt(2.0) / d : 1.0;
  Mat3 T;
  T << sc, 0, -sc * cx, 0, sc, -sc * cy, 0, 0, 1;
  return T;
}

Vec3 normalised_line(const Mat3& T, const Segment& s) {
  Vec3 l = (T * hom(s.x1, s.y1)).cross(T * hom(s.x2, s.y2));
  return l / l.norm();
}

std::vector<int> all_indices(std::size_t n) {
  std::vector<int> v(n);
  std::iota(v.begin(), v.end(), 0);
  return v;
}

double msac_score(const Mat3& H, const Segments& a, const Segments& b, double tol2,
                  std::vector<int>* inliers) {
  double score = 0;
  if (inliers) inliers->clear();
  for (std::size_t k = 0; k < a.size(); ++k) {
    const double r = line_residual(H, a[k], b[k]);
    const double r2 = std::isfinite(r) ? r * r : tol2;
    if (r2 < tol2 && inliers) inliers->push_back(int(k));
    score += std::min(r2, tol2);
  }
  return score;
}

// Levenberg-Marquardt on the signed point-to-line distances of the inliers (8 parameters, the
// homography scaled to unit Frobenius norm is re-normalised after each step).
Mat3 refine(const Mat3& H0, const Segments& a, const Segments& b, const std::vector<int>& idx) {
  auto residuals = [&](const Mat3& H, Eigen::VectorXd& r) {
    r.resize(Eigen::Index(2 * idx.size()));
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const Segment &A = a[std::size_t(idx[k])], &B = b[std::size_t(idx[k])];
      Vec3 l;
      if (!warped_line(H, B, l)) return false;
      r(Eigen::Index(2 * k)) = l.dot(hom(A.x1, A.y1));
      r(Eigen::Index(2 * k + 1)) = l.dot(hom(A.x2, A.y2));
    }
    return true;
  };
  Mat3 H = H0 / H0.norm();
  Eigen::VectorXd r, r2;
  if (!residuals(H, r)) return H0;
  double cost = r.squaredNorm(), lambda = 1e-3;
  for (int it = 0; it < 30; ++it) {
    Eigen::MatrixXd J(r.size(), 9);
    for (int p = 0; p < 9; ++p) {
      Mat3 Hp = H;
      const double h = 1e-7;
      Hp(p / 3, p % 3) += h;
      if (!residuals(Hp, r2)) return H0;
      J.col(p) = (r2 - r) / h;
    }
    const Eigen::MatrixXd JtJ = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::MatrixXd A = JtJ;
      A.diagonal() += lambda * (JtJ.diagonal().array() + 1e-12).matrix();
      const Eigen::VectorXd step = A.ldlt().solve(-g);
      Mat3 Hn = H;
      for (int p = 0; p < 9; ++p) Hn(p / 3, p % 3) += step(p);
      Hn /= Hn.norm();
      if (residuals(Hn, r2) && r2.squaredNorm() < cost) {
        improved = true;
        const double rel = (cost - r2.squaredNorm()) / std::max(cost, 1e-300);
        H = Hn, r = r2, cost = r2.squaredNorm(), lambda = std::max(lambda / 10, 1e-12);
        if (rel < 1e-12) return H;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  return H;
}

}  // namespace

double line_residual(const Mat3& H, const Segment& a, const Segment& b) {
  Vec3 l;
  if (!warped_line(H, b, l)) return std::numeric_limits<double>::infinity();
  return std::abs(l.dot(hom(a.x1, a.y1))) + std::abs(l.dot(hom(a.x2, a.y2)));
}

bool homography_from_lines(const Segments& a, const Segments& b, const std::vector<int>& idx_in, Mat3& H) {
  if (a.size() != b.size()) fail(ErrorKind::Usage, "homography_from_lines: a and b differ in size");
  const std::vector<int> idx = idx_in.empty() ? all_indices(a.size()) : idx_in;
  if (idx.size() < 4) return false;
  const Mat3 Ta = normaliser(a, idx), Tb = normaliser(b, idx);
  // G = H'^T with l_b ~ G l_a in normalised coordinates; two equations of l_b x (G l_a) = 0 each.
  Eigen::MatrixXd M(Eigen::Index(2 * idx.size()), 9);
  for (std::size_t k = 0; k < idx.size(); ++k) {
    const Vec3 la = normalised_line(Ta, a[std::size_t(idx[k])]);
    const Vec3 lb = normalised_line(Tb, b[std::size_t(idx[k])]);
    if (!la.allFinite() || !lb.allFinite()) return false;
    M.row(Eigen::Index(2 * k)).setZero();
    M.row(Eigen::Index(2 * k + 1)).setZero();
    for (int c = 0; c < 3; ++c) {
      M(Eigen::Index(2 * k), 6 + c) = lb.y() * la(c);
      M(Eigen::Index(2 * k), 3 + c) = -lb.z() * la(c);
      M(Eigen::Index(2 * k + 1), 0 + c) = lb.z() * la(c);
      M(Eigen::Index(2 * k + 1), 6 + c) = -lb.x() * la(c);
    }
  }
  Eigen::MatrixXd MtM = M.transpose() * M;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(MtM);
  if (es.info() != Eigen::Success) return false;
  const Eigen::VectorXd g = es.eigenvectors().col(0);
  // Degenerate when the null space is not 1-D (e.g. 3 concurrent lines of the 4).
  if (idx.size() == 4 && es.eigenvalues()(1) < 1e-12 * es.eigenvalues()(8)) return false;
  Mat3 G;
  G << g(0), g(1), g(2), g(3), g(4), g(5), g(6), g(7), g(8);
  const Mat3 Hn = G.transpose();
  H = Ta.inverse() * Hn * Tb;
  if (!H.allFinite() || std::abs(H.determinant()) < 1e-14 * std::pow(H.norm(), 3)) return false;
  H /= H.norm();
  return true;
}

void validate(const RansacOptions& o) {
  if (!(o.tol_px > 0 && o.tol_px < 1e4))
    fail(ErrorKind::Usage, "RansacOptions.tol_px must be in (0, 1e4): " + std::to_string(o.tol_px));
  if (o.min_iterations < 1 || o.max_iterations < o.min_iterations)
    fail(ErrorKind::Usage, "RansacOptions: need 1 <= min_iterations <= max_iterations");
  if (!(o.confidence > 0 && o.confidence < 1))
    fail(ErrorKind::Usage, "RansacOptions.confidence must be in (0, 1): " + std::to_string(o.confidence));
  if (!(o.lo_threshold_mult >= 1 && o.lo_threshold_mult < 100) || o.lo_lsq_iterations < 0)
    fail(ErrorKind::Usage, "RansacOptions: bad local-optimisation parameters");
}

RansacResult ransac_line_homography(const Segments& a, const Segments& b, const RansacOptions& opt) {
  validate(opt);
  if (a.size() != b.size()) fail(ErrorKind::Usage, "ransac_line_homography: a and b differ in size");
  RansacResult best;
  const std::size_t n = a.size();
  if (n < 4) return best;
  const double tol2 = opt.tol_px * opt.tol_px;
  std::mt19937_64 rng(opt.seed);
  best.score = std::numeric_limits<double>::infinity();
  int needed = opt.max_iterations;
  std::vector<int> sample(4), inl;
  for (int it = 0; it < std::max(needed, opt.min_iterations) && it < opt.max_iterations; ++it) {
    best.iterations = it + 1;
    // Draw 4 distinct correspondences.
    for (int s = 0; s < 4; ++s) {
      int k;
      do k = int(std::uniform_int_distribution<std::size_t>(0, n - 1)(rng));
      while (std::find(sample.begin(), sample.begin() + s, k) != sample.begin() + s);
      sample[std::size_t(s)] = k;
    }
    Mat3 H;
    if (!homography_from_lines(a, b, sample, H)) continue;
    double score = msac_score(H, a, b, tol2, &inl);
    if (score >= best.score) continue;
    // Local optimisation: least-squares re-fits on the inliers at a shrinking threshold.
    for (int lo = 0; lo < opt.lo_lsq_iterations; ++lo) {
      const double m =
          opt.lo_threshold_mult - (opt.lo_threshold_mult - 1) * lo / std::max(1, opt.lo_lsq_iterations - 1);
      std::vector<int> lo_inl;
      msac_score(H, a, b, tol2 * m * m, &lo_inl);
      Mat3 Hl;
      if (!homography_from_lines(a, b, lo_inl, Hl)) break;
      std::vector<int> inl_l;
      const double sl = msac_score(Hl, a, b, tol2, &inl_l);
      if (sl >= score) break;
      H = Hl, score = sl, inl = inl_l;
    }
    best.success = true;
    best.H = H, best.score = score, best.inliers = inl;
    const double w = double(inl.size()) / double(n);
    const double denom = std::log(1 - std::pow(w, 4));
    needed = denom < 0 ? int(std::ceil(std::log(1 - opt.confidence) / denom)) : opt.max_iterations;
  }
  if (best.success && opt.final_refinement && best.inliers.size() >= 4) {
    const Mat3 Hr = refine(best.H, a, b, best.inliers);
    std::vector<int> inl_r;
    const double sr = msac_score(Hr, a, b, tol2, &inl_r);
    if (sr <= best.score) best.H = Hr, best.score = sr, best.inliers = inl_r;
  }
  if (best.success) best.H /= best.H(2, 2) != 0 ? best.H(2, 2) : 1.0;
  return best;
}

double corner_error(const Mat3& H_est, const Mat3& H_gt, ImageSize size0) {
  const double W = size0.width - 1.0, Hh = size0.height - 1.0;
  const Mat3 M = H_est * H_gt;
  double e = 0;
  for (Point2 c : {Point2{0, 0}, Point2{W, 0}, Point2{0, Hh}, Point2{W, Hh}}) {
    const Point2 p = warp_point(M, c);
    e += std::hypot(p.x - c.x, p.y - c.y);
  }
  return e / 4;
}

HEstimate evaluate_homography(const Segments& matched0, const Segments& matched1, const Mat3& H_gt,
                              ImageSize size0, double thresh, const RansacOptions& opt) {
  HEstimate h;
  h.n_matches = int(matched0.size());
  if (matched0.size() < 3) return h;
  const RansacResult r = ransac_line_homography(matched0, matched1, opt);
  if (!r.success) return h;
  h.n_inliers = int(r.inliers.size());
  h.corner_error = corner_error(r.H, H_gt, size0);
  h.correct = std::isfinite(h.corner_error) && h.corner_error < thresh;
  return h;
}

}  // namespace dlsd::eval
