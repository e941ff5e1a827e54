#include "dlsd/eval/geometry.hpp"

#include <Eigen/LU>
#include <cmath>
#include <sstream>

#include "dlsd/error.hpp"

namespace dlsd::eval {

Point2 warp_point(const Mat3& H, Point2 p) {
  const double x = H(0, 0) * p.x + H(0, 1) * p.y + H(0, 2);
  const double y = H(1, 0) * p.x + H(1, 1) * p.y + H(1, 2);
  const double w = H(2, 0) * p.x + H(2, 1) * p.y + H(2, 2);
  return {x / w, y / w};
}

Segment warp_segment(const Mat3& H, const Segment& s) {
  const Point2 a = warp_point(H, {s.x1, s.y1}), b = warp_point(H, {s.x2, s.y2});
  return {a.x, a.y, b.x, b.y};
}

Segments warp_segments(const Mat3& H, const Segments& s) {
  Segments out;
  out.reserve(s.size());
  for (const Segment& l : s) out.push_back(warp_segment(H, l));
  return out;
}

namespace {

// One reference clip step on coordinate u (v = the other one) against the bound u >= 0.
// All right-hand sides use the values from before the step, as the vectorized reference does.
// Returns true when both endpoints are outside (the line is invalid).
bool clip_step(double& u0, double& v0, double& u1, double& v1) {
  const double ou0 = u0, ov0 = v0, ou1 = u1, ov1 = v1;
  const bool invalid = ou0 < 0 && ou1 < 0;
  if (ou0 < 0) {
    double den = ou1 - ou0;
    if (den == 0) den = 1e-6;
    const double r = ou1 / den;
    v0 = r * ov0 + (1 - r) * ov1;
    u0 = 0;
  }
  if (ou1 < 0) {
    double den = ou0 - ou1;
    if (den == 0) den = 1e-6;
    const double r = ou0 / den;
    v1 = r * ov1 + (1 - r) * ov0;
    u1 = 0;
  }
  return invalid;
}

// Upper bound u <= size-1 by mirroring (not bit-exact, exactly like the reference).
bool clip_step_upper(double& u0, double& v0, double& u1, double& v1, int size) {
  const double m = double(size) - 1.0;
  u0 = m - u0;
  u1 = m - u1;
  const bool invalid = clip_step(u0, v0, u1, v1);
  u0 = m - u0;
  u1 = m - u1;
  return invalid;
}

}  // namespace

bool clip_segment(Segment& s, ImageSize size, double min_len) {
  bool invalid = clip_step(s.y1, s.x1, s.y2, s.x2);
  invalid |= clip_step_upper(s.y1, s.x1, s.y2, s.x2, size.height);
  invalid |= clip_step(s.x1, s.y1, s.x2, s.y2);
  invalid |= clip_step_upper(s.x1, s.y1, s.x2, s.y2, size.width);
  const double dx = s.x2 - s.x1, dy = s.y2 - s.y1;
  const bool is_short = std::sqrt(dx * dx + dy * dy) < min_len;
  return !invalid && !is_short;
}

void check_homography(const Mat3& H, const char* what) {
  if (!H.allFinite()) fail(ErrorKind::Usage, std::string(what) + ": homography has non-finite entries");
  const double det = H.determinant();
  if (!(std::abs(det) > 1e-12 * std::pow(H.norm(), 3))) {
    std::ostringstream os;
    os << what << ": homography is singular (det " << det << ")";
    fail(ErrorKind::Usage, os.str());
  }
}

CommonLines common_lines(const Segments& lines0, const Segments& lines1, const Mat3& H, ImageSize size0,
                         double min_len) {
  check_homography(H, "common_lines");
  const Mat3 Hinv = H.inverse();
  CommonLines c;
  for (std::size_t i = 0; i < lines0.size(); ++i) {
    Segment w = warp_segment(H, lines0[i]);
    if (!clip_segment(w, size0, min_len)) continue;
    c.lines0.push_back(warp_segment(Hinv, w));
    c.index0.push_back(int(i));
  }
  for (std::size_t i = 0; i < lines1.size(); ++i) {
    Segment w = warp_segment(Hinv, lines1[i]);
    if (!clip_segment(w, size0, min_len)) continue;
    c.lines1.push_back(w);
    c.index1.push_back(int(i));
  }
  return c;
}

}  // namespace dlsd::eval
