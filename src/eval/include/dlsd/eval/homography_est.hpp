// Homography estimation from line correspondences and the reference's correctness criterion
// (deeplsd-facts.md 8.5, after `homography_est.ransac_line_homography` and `H_estimation`).
//
// Correspondence k pairs a[k] (in the target image, "image 0") with b[k] (in the source image,
// "image 1"); the estimated H maps source points to target points: a ~ H b.
#pragma once

#include <cstdint>
#include <vector>

#include "dlsd/eval/geometry.hpp"

namespace dlsd::eval {

// |l.a0| + |l.a1|: the distances of a's endpoints to the infinite line through H b0, H b1.
double line_residual(const Mat3& H, const Segment& a, const Segment& b);

// DLT on line coordinates (l_b ~ H^T l_a), with Hartley normalisation of the endpoints, over the
// correspondences `idx` (>= 4; all when empty). Returns false for a degenerate set.
bool homography_from_lines(const Segments& a, const Segments& b, const std::vector<int>& idx, Mat3& H);

struct RansacOptions {
  double tol_px = 5.0;  // inlier: residual^2 < tol^2 (MSAC score truncated there)
  int min_iterations = 1000;
  int max_iterations = 10000;
  double confidence = 0.9999;
  std::uint64_t seed = 0;
  int lo_lsq_iterations = 4;                 // local optimisation: re-fits on the inliers
  double lo_threshold_mult = 1.41421356237;  // LO starts at tol * mult and shrinks to tol
  bool final_refinement = true;              // Levenberg-Marquardt on the point-to-line residuals
};
void validate(const RansacOptions& o);

struct RansacResult {
  bool success = false;
  Mat3 H = Mat3::Identity();
  std::vector<int> inliers;
  int iterations = 0;
  double score = 0;  // MSAC cost (lower is better)
};

// LO-MSAC on minimal sets of 4 line correspondences.
RansacResult ransac_line_homography(const Segments& a, const Segments& b, const RansacOptions& opt = {});

// Mean over the 4 corners of image 0 of |c - H_est(H_gt(c))| (H_gt: 0 -> 1, H_est: 1 -> 0).
double corner_error(const Mat3& H_est, const Mat3& H_gt, ImageSize size0);

// The per-pair homography-estimation score of the reference: 0 with fewer than 3 matches or a
// failed estimate, else 1 if corner_error < thresh (3 px, hard-coded in the reference).
struct HEstimate {
  bool correct = false;
  int n_matches = 0, n_inliers = 0;
  double corner_error = -1;  // -1 when no estimate
};
// matched0 (image 0) and matched1 (image 1 coordinates) are the k-th matched pairs.
HEstimate evaluate_homography(const Segments& matched0, const Segments& matched1, const Mat3& H_gt,
                              ImageSize size0, double thresh = 3.0, const RansacOptions& opt = {});

}  // namespace dlsd::eval
