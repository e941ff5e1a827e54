// Runs detectors over a protocol's pairs (line metrics + homography estimation) and over a York
// Urban set (VP metrics), collecting what the report prints.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "dlsd/eval/detectors.hpp"
#include "dlsd/eval/homography_est.hpp"
#include "dlsd/eval/line_metrics.hpp"
#include "dlsd/eval/protocols.hpp"
#include "dlsd/eval/vp_metrics.hpp"
#include "dlsd/eval/york_urban.hpp"

namespace dlsd::eval {

struct RunOptions {
  MatchOptions match;
  // Homography estimation, two flavours: `h_estimation` as the reference (its quirk, facts 8.5:
  // the LBD descriptors of both line sets are computed on image 0, so appearance changes of
  // image 1 do not matter), `h_estimation_image1` with the image-1 lines described on image 1.
  bool h_estimation = true;
  bool h_estimation_image1 = true;
  RansacOptions ransac;
  double h_thresh = 3.0;  // corner error in px for a correct homography
};

struct PairSummary {
  std::string name;
  int n_lines0 = 0, n_lines1 = 0, n_common0 = 0, n_common1 = 0;
  int struct_matches = 0, orth_matches = 0;
  std::array<double, 5> struct_rep{}, struct_loc{}, orth_rep{}, orth_loc{};
  HEstimate h, h_image1;
};

struct DetectorRun {
  std::string detector;
  std::vector<PairSummary> pairs;
  AggregateMetrics agg;
  double h_score = 0;         // fraction of pairs with a correct homography (NaN: not run)
  double h_score_image1 = 0;  // the same with LBD of image-1 lines on image 1
  double ms_per_image = 0;    // detector wall time
};

struct ProtocolRun {
  std::string dataset, variant;
  std::uint64_t seed = 0;
  std::vector<DetectorRun> runs;
};

// Progress callback: called once per finished pair (or image).
using Tick = std::function<void()>;

// All `detectors` on the pairs (which should share one variant: they form one table).
ProtocolRun run_pairs(const std::string& dataset, const std::vector<PairSpec>& pairs,
                      const std::vector<NamedDetector>& detectors, const RunOptions& opt,
                      const Tick& tick = {});

inline const std::vector<double> kConsistencyTolerances{1, 2, 3, 4, 5, 6, 7, 8, 9, 10};

struct VpRun {
  std::string detector;
  int n_images = 0;
  double mean_error_deg = 0;        // mean over images of the per-image mean (clipped at 10)
  // Over all GT VPs of the set, errors not clipped and a missed VP counted 90 deg: the median
  // and mean that issue 23 quotes (the median shows precision, the mean misses).
  double median_error_deg = 0;
  double mean_error_miss90_deg = 0;
  double auc = 0;                   // AUC / 10 of the recall curve, in [0, 1]
  std::vector<double> recall;       // at 0, 0.5, ..., 10 deg
  std::vector<double> consistency;  // at kConsistencyTolerances, mean over images
  double vps_per_image = 0;
};

// VP estimator: segments -> homogeneous VPs. Empty std::function = not available.
using VpEstimator = std::function<std::vector<Vec3>(const Segments&)>;
// The settings of the eval's VP search that `deeplsd eval` exposes (the rest: threshold 1.5 px,
// min support 2, facts 8.6). Each is the refine::VpOptions field of the same name.
struct VpSearch {
  // Angle cap: 0 is the reference's residual alone; 1 deg helps on the synthetic Manhattan
  // scenes but not on York Urban (issue 23: docs/eval.md "Vanishing points", README "VPs").
  double max_angle_deg = 0;
  std::uint64_t seed = 0;  // RANSAC seed
  // Off: the search's models as they are, as the reference evaluates Progressive-X's.
  bool merge_duplicates = false;
  // 1: the reference's L / L_max weights (README "VP search" has the other weightings).
  double length_weight = 1;
};
// The refine module's detector with these settings when it is built, else an empty function.
VpEstimator default_vp_estimator(const VpSearch& search = {});

std::vector<VpRun> run_vp(const YorkUrbanSet& set, const std::vector<NamedDetector>& detectors,
                          const VpEstimator& estimate, const Tick& tick = {});

}  // namespace dlsd::eval
