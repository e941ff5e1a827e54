// The DeepLSD training loss (facts 6.4) and its gradient with respect to the network outputs.
#pragma once

#include <cstddef>

namespace dlsd::cpu {

struct LossValues {
  double total = 0;  // mean over images of (df + angle)
  double df = 0;     // mean over images of the DF term
  double angle = 0;  // mean over images of the angle term
};

// Per image i with mask M = valid * [gt_df < r], N_i = max(sum M, 1):
//   L_df_i  = sum |df_norm - (-log(gt_df / r + 1e-6))| * M / N_i
//   L_ang_i = sum min(d^2, (pi - |d|)^2) * M / N_i,  d = line_level - gt_af
// total = mean_i (L_df_i + L_ang_i). All arrays are [n, hw]; valid may be null (all valid).
// When g_df_norm / g_line_level are non-null they receive d total / d output (overwritten);
// |.|' at 0 is 0 and the min picks the first branch on ties, as PyTorch's autograd does.
LossValues deeplsd_loss(int n, std::size_t hw, const float* df_norm, const float* line_level,
                        const float* gt_df, const float* gt_af, const float* valid, float r, float* g_df_norm,
                        float* g_line_level);

}  // namespace dlsd::cpu
