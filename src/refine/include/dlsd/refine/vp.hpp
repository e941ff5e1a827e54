// Vanishing-point detection from line segments: multi-model fitting with an unknown number of
// VPs, in the spirit of Progressive-X (Barath & Matas, ICCV 2019): proposals come from a
// RANSAC whose score is measured against the compound model of the VPs found so far, and an
// accepted proposal triggers Progressive-X's model competition (PEARL's energy with a label cost
// per model: segments are relabelled, models refitted, models that do not pay for themselves or
// lose their support removed). After the search, a VP that mostly re-explains the members of
// a stronger one (a near-duplicate) is merged into it, so each direction is reported once.
//
// Residual: Tardif's d_VP (ICCV 2009), the orthogonal distance of a segment endpoint to the line
// through the segment's midpoint and the VP (the same residual as the reference refinement,
// facts 7.4/7.5). VPs are homogeneous unit 3-vectors [x, y, w] in pixel coordinates (x = column,
// y = row, y down): w = 0 is a VP at infinity, the pixel position is (x / w, y / w).
//
// Deterministic: the same segments, options and seed give the same result, bit for bit.
// Thread safety: free functions without state; any number of threads may call them.
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "dlsd/segment.hpp"

namespace dlsd::refine {

using Vp = std::array<double, 3>;  // homogeneous [x, y, w], unit norm, arbitrary sign

struct VpOptions {
  double threshold = 1.0;        // inlier threshold on d_VP in pixels (reference: 1.0 in refine)
  int min_support = 10;          // VPs with fewer member segments are dropped (reference: 10)
  int max_models = 0;            // 0 = unlimited
  int max_proposals = 10;        // proposal rounds (the reference's Progressive-X hard-codes 10)
  int ransac_iterations = 2000;  // upper bound per proposal (adaptive stop by `confidence`)
  double confidence = 0.99;
  // Energy a VP must save to be kept in the model competition, in units of one outlier segment
  // (PEARL's label cost; the reference calls Progressive-X with 2, its minimum point number).
  double label_cost = 2;
  // After the search, merge each VP most of whose members are inliers of a VP with more members
  // into it (our addition: one VP per direction). Progressive-X returns its models as they are;
  // `deeplsd eval` does the same unless --vp-merge-duplicates.
  bool merge_duplicates = true;
  // Segments weigh (L / L_max)^length_weight in the proposals' scores and in the refits, on top
  // of d_VP, which already grows with L. 1 is the reference's (its Progressive-X call passes
  // weights L / L_max); 0 weighs every segment alike, the least-squares choice when endpoints
  // carry the noise (d_VP is then about as noisy for a long segment as for a short one).
  double length_weight = 1;
  std::uint64_t seed = 0;
  // Angle cap A in degrees (0 = none, the reference's residual): the detection scores a segment
  // by max(L / 2, threshold / sin A) * sin(angle to the VP) instead of d_VP = (L / 2) sin(angle),
  // so no segment supports a VP more than A off its direction. Without it a 20 px segment is an
  // inlier of any VP within 8.6 deg (1.5 px), and the intersections of clutter collect the short
  // edges of a weak VP before it is proposed (issue 23, README). Long segments are unchanged; the
  // VP refits stay d_VP. `deeplsd eval --vp-max-angle` sets it (README "VPs": 1 deg helps on
  // the synthetic Manhattan scenes, not on York Urban).
  double max_angle_deg = 0;
};

struct VpResult {
  std::vector<Vp> vps;
  std::vector<int> assignment;  // per segment: index into vps, -1 for none
};

// d_VP: distance of the first endpoint of s to the line through its midpoint and v (pixels).
// Symmetric in the endpoints. Returns the half length when v coincides with the midpoint.
double vp_residual(const Segment& s, const Vp& v);

// Each segment gets the VP of smallest d_VP if it is < threshold (strict), else -1.
std::vector<int> assign_vps(const Segments& segs, const std::vector<Vp>& vps, double threshold);

// Length-weighted least squares VP of the member segments: minimises
// sum_j (len_j / len_max) * d_VP(s_j, v)^2 by iteratively reweighted eigen-solves (the residual
// is exactly d_VP = (len/2) |l.v| / |v_xy - v_w m| for the unit line l, see vp.cpp).
// At least 2 members; throws Error(Usage) otherwise.
Vp fit_vp(const Segments& segs, const std::vector<int>& members);

// Detects an unknown number of VPs; the assignment is by the detection's residual (d_VP, or the
// angle-capped one), under `threshold`. Throws Error(Usage) for invalid options.
VpResult detect_vps(const Segments& segs, const VpOptions& opt = {});

}  // namespace dlsd::refine
