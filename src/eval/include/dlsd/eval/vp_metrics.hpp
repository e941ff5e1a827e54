// Vanishing-point metrics (deeplsd-facts.md 8.6, `evaluate_vp_estimation.py`). The VPs are
// inputs (VP estimation lives in src/refine): homogeneous image points (x, y, w) in 0-based pixels.
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "dlsd/eval/geometry.hpp"

namespace dlsd::eval {

// Pinhole intrinsics in 0-based pixels.
struct Intrinsics {
  double f = 0, px = 0, py = 0;
};
void validate(const Intrinsics& K);

// Image VP of a camera-frame direction d: K diag(1, -1, 1) d (York Urban convention, data README).
Vec3 vp_from_direction(const Vec3& d, const Intrinsics& K);
// Inverse: normalise by w if |w| > 1e-5, K^-1, flip y, unit norm.
Vec3 direction_from_vp(const Vec3& vp, const Intrinsics& K);

// Per-GT-VP angular errors in degrees after Hungarian matching on |cos| (maximising), clipped at
// `clip_deg`; GT VPs left unmatched (fewer predictions) get clip_deg.
std::vector<double> vp_errors(const std::vector<Vec3>& pred_vps, const std::vector<Vec3>& gt_dirs,
                              const Intrinsics& K, double clip_deg = 10.0);
inline constexpr double kVpErrorClip = 10.0;
// vp_errors' clip for the unclipped summary below: an angle between directions is at most 90
// deg, so with this clip only a missed GT VP gets 90.
inline constexpr double kVpErrorMissed = 90.0;

// Median of errors (0 for none): with kVpErrorMissed errors, the median error over a set's GT
// VPs, the figure issue 23 quotes next to the reference's clipped mean.
double vp_median(std::vector<double> errors_deg);

// Recall curve recall(t) = #(error < t) / #errors for t = 0, 0.5, ..., 10 deg (21 values) and its
// AUC = sum(recall) * 0.5 / 10, i.e. normalised to [0, 1] (the value the reference prints).
std::vector<double> vp_recall_curve(const std::vector<double>& errors_deg);
double vp_auc(const std::vector<double>& errors_deg);

// Distance of segment s's first endpoint to the line through its midpoint and vp.
double line_vp_distance(const Segment& s, const Vec3& vp);

// Consistency of GT lines (label 1..K = GT cluster, other values ignored) with predicted VPs:
// clusters are assigned to VPs by the Hungarian method on the mean distance per cluster; for each
// tolerance t the score is #(lines of assigned clusters with distance < t) / #labelled lines.
std::vector<double> vp_consistency(const Segments& gt_lines, const std::vector<int>& labels,
                                   const std::vector<Vec3>& pred_vps, const std::vector<double>& tolerances);

}  // namespace dlsd::eval
