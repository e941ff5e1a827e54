// Line refinement against a line distance field (DF) and line angle field (AF), with optional
// vanishing points: DeepLSD's second stage (Pautrat et al., CVPR 2023, section 3.3; the
// reference is line_refinement/line_vp_optim.cpp, described in docs/deeplsd-facts.md section 7).
//
// Per segment, 2 unknowns: the perpendicular offset d of the midpoint and the angle theta; the
// length is fixed. Cost (facts 7.4), over the n = 10 intervals of the segment:
//   lambda_df / 11 * sum_{i=0..10} DF(p_i)^2 + lambda_angle / 9 * sum_{i=1..9} (1 - cos(A(p_i) - theta))^2
//   + lambda_vp * d_VP^2   (only for a segment assigned to a VP, i.e. d_VP < t_VP)
// with the DF flattened above 1.1 and padded, read bicubically, and A read by nearest neighbour.
// With VPs, line solves alternate with VP reassignment and refits for 5 rounds (facts 7.5).
// Every segment is an independent Ceres problem; they are spread over a pool of threads. The
// result does not depend on the number of threads.
//
// Thread safety: refine() keeps no state; any number of threads may call it.
#pragma once

#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/refine/vp.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::refine {

// How each segment's 2-parameter problem is solved. Both run Levenberg-Marquardt with Ceres'
// defaults (facts 7.4); Builtin replays Ceres' iteration without building a ceres::Problem per
// segment (several times faster), Ceres calls ceres::Solve (DENSE_QR) exactly like the reference.
enum class LineSolver { Builtin, Ceres };

struct Options {
  double lambda_df = 1.0;         // lambda_D
  double lambda_angle = 1.0;      // lambda_A (the reference's lambda_grad)
  double lambda_vp = 0.2;         // lambda_V (paper / LineRefiner script; the model default is 0.5)
  bool use_vps = true;            // VP term and alternation with VP refits
  int outer_iterations = 5;       // rounds with VPs (always 1 without)
  int max_solver_iterations = 0;  // Ceres LM iterations per solve; 0 = reference (20 with VPs, 100 without)
  double vp_threshold = 1.0;      // t_VP in pixels: assignment and VP-term cut-off
  bool df_fourth_root = false;    // refine on DF^(1/4) (DeepLSD.detect_afm_lines) instead of DF
  double df_flat_above = 1.1;     // DF values above this are replaced by df_flat_value (facts 7.2)
  double df_flat_value = 2.0;
  // The reference weighs every member line of VP i by the length of line number i (facts 7.5
  // QUIRK). false: each member by its own length (our default); true: reproduce the reference.
  bool reference_vp_weights = false;
  LineSolver solver = LineSolver::Builtin;
  int num_threads = 2;  // 0 = hardware concurrency
  VpOptions vp;         // initial VP detection (threshold is overwritten by vp_threshold)

  // The two reference entry points (facts 7.1):
  static Options line_refiner();      // scripts/line_refinement.py: raw DF, lambda_vp 0.2
  static Options deeplsd_optimize();  // DeepLSD(optimize=True): DF^(1/4), lambda_vp 0.5
};

// Optional starting state. Empty vectors mean "compute it".
struct Initial {
  std::vector<double> orientations;  // theta per segment (reference: get_line_orientation)
  std::vector<Vp> vps;               // with `assignment`: skip the VP detection
  std::vector<int> assignment;
};

struct Result {
  Segments lines;               // same order and count as the input; endpoint order kept
  std::vector<Vp> vps;          // empty without VPs
  std::vector<int> assignment;  // per segment, -1 = none (all -1 without VPs)
  long solves = 0;              // line solves and their total Ceres iterations (diagnostics)
  long iterations = 0;
};

// df: distance field in pixels; af: line angle field in radians, either DeepLSD's line_level in
// [0, pi) or an oriented field in [0, 2 pi) (dlsd/fields/orientation.hpp). Same size. Sample (x, y) of a
// field sits at pixel coordinate (x, y). Throws Error(Usage) for bad options or sizes and
// Error(Input) for non-finite field values or segments.
Result refine(ImageView<const float> df, ImageView<const float> af, const Segments& segs,
              const Options& opt = {}, const Initial& init = {});

// Initial angle per segment, DeepLSD's get_line_orientation (facts 3.2 step 5): the direction of
// the segment modulo pi, flipped by pi when that agrees better with the circular mean of the
// angle field at 10 points (nearest neighbour, half to even, clamped). Result in [-pi, pi).
std::vector<double> line_orientations(ImageView<const float> af, const Segments& segs);

}  // namespace dlsd::refine
