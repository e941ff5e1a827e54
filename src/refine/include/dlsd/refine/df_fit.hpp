// Sub-pixel line fit to a distance field: an addition of this project, not part of the DeepLSD
// reference (docs/refine.md, "DF fit").
//
// Why: a segment detected by LSD on the surrogate gradient (r - DF) is the magnitude-weighted
// centroid of the pixels of its region, and the region is cut at integer pixels (DF < 2 px). For
// a line at fractional offset f from the pixel grid the cut is asymmetric, which biases the
// centroid by up to ~0.15 px depending on f; the reference's refinement reads the DF by
// interpolation, whose minimum along a line also snaps towards pixel centres. Under a homography
// f changes, so both biases show up as localization error. A distance field, however, says how
// far each pixel centre is from the line: fitting the line so that its unsigned distance to each
// nearby pixel centre equals the DF there uses the field only at its samples, with no
// interpolation, and the phase bias cancels.
//
// Per segment, with centre c, direction u(theta), normal n(theta), offset d:
//   s_i = n . (x_i - c) - d                 signed distance of pixel centre x_i to the line
//   e_i = |s_i| - DF(x_i)                  residual (sign of s_i frozen per Gauss-Newton step)
//   minimize sum_i huber(e_i) over (d, theta)
// over the pixels with |s_i| < band, DF(x_i) < df_max and at least end_margin from both ends
// (near an end the DF measures the distance to the endpoint, not to the line). A fit that moves
// the line by more than max_shift, turns it by more than max_turn_deg, has support on one side
// only or a large mean residual is rejected and the segment is kept as it was: that guards
// against jumping to a neighbouring line and against fields that show no clean line.
//
// Thread safety: stateless; any number of threads may call it.
#pragma once

#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::refine {

// Defaults chosen on the York Urban synthetic clean pairs with the bundled model (Orth-LE@50 of
// `deeplsd` over the 51 pairs: band/df_max/huber 2/2/0.3 0.169, 1.5/1.5/0.3 0.168, 1.2/1.2/0.3
// 0.196, 2/1.5/0.2 0.174, 1.5/2/0.2 0.156, 1.5/2/0.1 0.152, 1.3/2/0.1 0.162; docs/refine.md).
struct DfFitOptions {
  double band = 1.5;          // pixels whose distance to the current line is below this take part
  double df_max = 2.0;        // ... and whose DF is below this (px)
  double end_margin = 2.0;    // px kept free at each end of the segment
  double huber = 0.1;         // px: residuals beyond this are down-weighted (IRLS, Huber weights)
  int iterations = 8;         // Gauss-Newton / IRLS steps
  int min_pixels = 8;         // fewer support pixels: keep the segment unchanged
  double max_shift = 1.0;     // px, at the segment's centre
  double max_turn_deg = 3.0;  // degrees
  // Acceptance of the fitted line: each side holds at least this fraction of the support
  // pixels, and their mean |residual| is at most max_mean_residual (px).
  double min_side_fraction = 0.1;
  double max_mean_residual = 0.5;
  void validate() const;  // throws Error(Usage)
};

struct DfFitResult {
  Segments lines;         // same order and count as the input; endpoint order kept
  std::vector<char> fit;  // 1 where the fit was applied, 0 where the segment was kept
};

// df: distance field in pixels, sample (x, y) at pixel coordinate (x, y) (pixel centres), the
// convention of dlsd::Segment. Throws Error(Usage) for bad options or an empty field and
// Error(Input) for non-finite segments. Non-finite DF values are skipped.
DfFitResult fit_to_distance_field(ImageView<const float> df, const Segments& segs,
                                  const DfFitOptions& opt = {});

}  // namespace dlsd::refine
