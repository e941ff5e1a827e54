// One-to-one segment matching under a known homography and the per-pair line-detection metrics
// of the reference (deeplsd-facts.md 8.4, 8.5; `match_segments_1_to_1`, `compute_repeatability`
// with rep_type 'num', `compute_loc_error`).
#pragma once

#include <array>
#include <vector>

#include "dlsd/eval/geometry.hpp"

namespace dlsd::eval {

enum class LineDistance { Structural, Orthogonal };
const char* to_string(LineDistance d);

struct MatchOptions {
  double dist_thresh = 5.0;        // px
  double angle_thresh_deg = 30.0;  // unoriented angle
  double overlap_thresh = 0.5;     // symmetric overlap must be > this
  double min_overlap_orth = 0.5;   // orthogonal distance: min overlap below which D = max(D)
};
void validate(const MatchOptions& o);

struct Match {
  int i0 = 0, i1 = 0;  // indices into the two matched sets
  double distance = 0;
};

// Gated Hungarian matching of a (rows) against b (columns), both in the same frame; sorted by
// increasing distance (stable; equal distances are in row order, the reference's order of ties
// is arbitrary).
std::vector<Match> match_segments(const Segments& a, const Segments& b, LineDistance dist,
                                  const MatchOptions& opt = {});

inline constexpr std::array<double, 5> kRepThresholds{1, 2, 3, 4, 5};
inline constexpr std::array<int, 5> kLocCounts{10, 25, 50, 100, 300};

struct DistanceMetrics {
  std::vector<Match> matches;      // indices into CommonLines::lines0 / lines1
  std::array<int, 5> n_correct{};  // #(distance <= t) for t in kRepThresholds
  std::array<double, 5> rep{};     // n_correct / min(n_common0, n_common1); 0 without matches
  std::array<double, 5> loc{};     // mean of the k smallest distances; NaN without matches
};

struct PairMetrics {
  int n_lines0 = 0, n_lines1 = 0;  // before the restriction
  CommonLines common;
  DistanceMetrics structural, orthogonal;
  double num_lines() const { return (n_lines0 + n_lines1) / 2.0; }
  const DistanceMetrics& get(LineDistance d) const {
    return d == LineDistance::Structural ? structural : orthogonal;
  }
};

DistanceMetrics distance_metrics(const std::vector<Match>& matches, std::size_t n_common0,
                                 std::size_t n_common1);

// Facts 8.2 + 8.4 + 8.5 for one pair: lines0 in image 0 (size0), lines1 in image 1, H: 0 -> 1.
PairMetrics evaluate_pair(const Segments& lines0, const Segments& lines1, const Mat3& H, ImageSize size0,
                          const MatchOptions& opt = {});

// Mean over pairs the way the evaluation script does it: repeatability counts a pair without
// matches as 0, localization error skips it.
struct AggregateMetrics {
  int n_pairs = 0;
  double num_lines = 0;
  std::array<double, 5> struct_rep{}, struct_loc{}, orth_rep{}, orth_loc{};
};
AggregateMetrics aggregate(const std::vector<PairMetrics>& pairs);

}  // namespace dlsd::eval
