// The building blocks of refine(): the preprocessed fields and the Ceres cost functions.
// Public so that tests can check them (ceres::GradientChecker); not needed by users.
#pragma once

#include <ceres/ceres.h>
#include <ceres/cubic_interpolation.h>

#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/refine/vp.hpp"

namespace dlsd::refine {

inline constexpr int kPad = 3;         // padding rings of the DF (facts 7.2)
inline constexpr int kIntervals = 10;  // n_opt: 11 DF samples, 9 interior angle samples

// DF flattened and padded for the bicubic interpolator, plus cos/sin of the angle field.
class Fields {
 public:
  Fields(ImageView<const float> df, ImageView<const float> af, bool fourth_root, double flat_above,
         double flat_value);
  Fields(const Fields&) = delete;
  Fields& operator=(const Fields&) = delete;

  int width() const { return w_; }
  int height() const { return h_; }
  // Bicubic (Catmull-Rom) DF at (x, y) with its derivatives; clamped outside the padded grid.
  // The same arithmetic as ceres::BiCubicInterpolator on ceres::Grid2D (rows [-3, h + 3), cols
  // [-3, w + 3)), written out for speed; `padded_grid()` gives that grid for comparison.
  void df(double x, double y, double* f, double* dfdx, double* dfdy) const;
  ceres::Grid2D<double, 1> padded_grid() const {
    return {df_pad_.data(), -kPad, h_ + kPad, -kPad, w_ + kPad};
  }
  // Nearest-neighbour cos/sin of the angle field: clamp to the image, round half away from 0.
  void angle(double x, double y, double* c, double* s) const;

 private:
  int w_, h_;
  std::vector<double> df_pad_, cos_, sin_;
};

// Residuals of one segment, parameters x = [d, theta] (one block of size 2). Centre (cx, cy) and
// length len are fixed. Residuals (already scaled by the square roots of their weights):
// 11 DF samples, then 9 angle samples if lambda_angle > 0, then 1 VP residual if vp != nullptr.
class LineCost final : public ceres::CostFunction {
 public:
  LineCost(const Fields& f, double cx, double cy, double len, double lambda_df, double lambda_angle,
           double lambda_vp, const Vp* vp);
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override;

 private:
  const Fields& f_;
  double cx_, cy_, len_, wdf_, wang_, wvp_;
  const Vp* vp_;
};

// d_VP of a fixed segment (first endpoint p, midpoint m) as a function of the VP (size 3, to be
// used with ceres::SphereManifold<3>): the residual of the VP refit (facts 7.5).
struct VpResidual {
  double px, py, mx, my;
  template <class T>
  bool operator()(const T* v, T* r) const {
    const T l1 = my * v[2] - v[1];
    const T l2 = v[0] - mx * v[2];
    const T l3 = mx * v[1] - my * v[0];
    const T n2 = l1 * l1 + l2 * l2;
    if (!(n2 > T(0))) {
      r[0] = T(0);
      return true;
    }
    r[0] = ceres::abs(px * l1 + py * l2 + l3) / ceres::sqrt(n2);
    return true;
  }
};

}  // namespace dlsd::refine
