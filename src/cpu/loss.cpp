#include "dlsd/cpu/loss.hpp"

#include <cmath>
#include <numbers>

namespace dlsd::cpu {

LossValues deeplsd_loss(int n, std::size_t hw, const float* df_norm, const float* line_level,
                        const float* gt_df, const float* gt_af, const float* valid, float r, float* g_df_norm,
                        float* g_line_level) {
  constexpr double kPi = std::numbers::pi;
  LossValues out;
  for (int i = 0; i < n; ++i) {
    const std::size_t o = std::size_t(i) * hw;
    double cnt = 0;
    for (std::size_t j = 0; j < hw; ++j)
      if ((!valid || valid[o + j] != 0.f) && gt_df[o + j] < r) cnt += valid ? valid[o + j] : 1.0;
    const double norm = cnt > 0 ? cnt : 1.0;
    const double gscale = 1.0 / (norm * n);
    double ldf = 0, lang = 0;
    for (std::size_t j = 0; j < hw; ++j) {
      const double m = (gt_df[o + j] < r) ? (valid ? double(valid[o + j]) : 1.0) : 0.0;
      double gd = 0, ga = 0;
      if (m != 0) {
        // Same float rounding of the target as PyTorch: -log(gt/r + 1e-6) in float32.
        const float target = -std::log(gt_df[o + j] / r + 1e-6f);
        const double e = double(df_norm[o + j]) - double(target);
        ldf += std::abs(e) * m;
        gd = (e > 0 ? 1.0 : (e < 0 ? -1.0 : 0.0)) * m;
        const double d = double(line_level[o + j]) - double(gt_af[o + j]);
        const double a = d * d, b = (kPi - std::abs(d)) * (kPi - std::abs(d));
        if (a <= b) {
          lang += a * m;
          ga = 2 * d * m;
        } else {
          lang += b * m;
          ga = -2 * (kPi - std::abs(d)) * (d > 0 ? 1.0 : (d < 0 ? -1.0 : 0.0)) * m;
        }
      }
      if (g_df_norm) g_df_norm[o + j] = float(gd * gscale);
      if (g_line_level) g_line_level[o + j] = float(ga * gscale);
    }
    out.df += ldf / norm / n;
    out.angle += lang / norm / n;
  }
  out.total = out.df + out.angle;
  return out;
}

}  // namespace dlsd::cpu
