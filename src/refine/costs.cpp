// The per-segment cost of facts 7.4 with analytic derivatives (the VP part through Jets).
#include "dlsd/refine/costs.hpp"

#include <ceres/jet.h>

#include <cmath>

namespace dlsd::refine {

LineCost::LineCost(const Fields& f, double cx, double cy, double len, double lambda_df, double lambda_angle,
                   double lambda_vp, const Vp* vp)
    : f_(f),
      cx_(cx),
      cy_(cy),
      len_(len),
      // ScaledLoss(NULL, a) on a block equals residuals scaled by sqrt(a).
      wdf_(std::sqrt(lambda_df / (kIntervals + 1))),
      wang_(lambda_angle > 0 ? std::sqrt(lambda_angle / (kIntervals - 1)) : 0.0),
      wvp_(vp != nullptr && lambda_vp > 0 ? std::sqrt(lambda_vp) : 0.0),
      vp_(wvp_ > 0 ? vp : nullptr) {
  set_num_residuals((kIntervals + 1) + (wang_ > 0 ? kIntervals - 1 : 0) + (vp_ ? 1 : 0));
  mutable_parameter_block_sizes()->push_back(2);
}

bool LineCost::Evaluate(double const* const* params, double* r, double** jacobians) const {
  const double d = params[0][0], th = params[0][1];
  const double ux = std::cos(th), uy = std::sin(th);
  const double nx = -uy, ny = ux;  // normal = (cos(th + pi/2), sin(th + pi/2))
  const double cx = cx_ + d * nx, cy = cy_ + d * ny;
  double* J = jacobians != nullptr ? jacobians[0] : nullptr;  // row-major, 2 columns
  int k = 0;
  // p_i = c' + t L u, t = i/10 - 1/2: dp/dd = n, dp/dtheta = -d u + t L n.
  for (int i = 0; i <= kIntervals; ++i, ++k) {
    const double t = double(i) / kIntervals - 0.5;
    const double px = cx + t * len_ * ux, py = cy + t * len_ * uy;
    double f, fx, fy;
    f_.df(px, py, &f, &fx, &fy);
    r[k] = wdf_ * f;
    if (J) {
      J[2 * k] = wdf_ * (fx * nx + fy * ny);
      J[2 * k + 1] = wdf_ * (fx * (-d * ux + t * len_ * nx) + fy * (-d * uy + t * len_ * ny));
    }
  }
  // The angle is read by nearest neighbour: constant in position, so only theta acts.
  if (wang_ > 0)
    for (int i = 1; i < kIntervals; ++i, ++k) {
      const double t = double(i) / kIntervals - 0.5;
      double ca, sa;
      f_.angle(cx + t * len_ * ux, cy + t * len_ * uy, &ca, &sa);
      r[k] = wang_ * (1.0 - (ca * ux + sa * uy));
      if (J) {
        J[2 * k] = 0.0;
        J[2 * k + 1] = wang_ * (ca * uy - sa * ux);
      }
    }
  if (vp_) {
    // Distance of the first endpoint c' - (L/2) u to the line through c' and the VP.
    using Jet = ceres::Jet<double, 2>;
    const Jet jd(d, 0), jt(th, 1);
    const Jet jux = cos(jt), juy = sin(jt);
    const Jet jcx = cx_ - jd * juy, jcy = cy_ + jd * jux;
    const Jet x1 = jcx - 0.5 * len_ * jux, y1 = jcy - 0.5 * len_ * juy;
    const Vp& v = *vp_;
    const Jet l1 = jcy * v[2] - v[1], l2 = v[0] - jcx * v[2], l3 = jcx * v[1] - jcy * v[0];
    const Jet n2 = l1 * l1 + l2 * l2;
    Jet res(0.0);
    if (n2.a > 0) res = abs(x1 * l1 + y1 * l2 + l3) / sqrt(n2);
    r[k] = wvp_ * res.a;
    if (J) {
      J[2 * k] = wvp_ * res.v[0];
      J[2 * k + 1] = wvp_ * res.v[1];
    }
    ++k;
  }
  return true;
}

}  // namespace dlsd::refine
