// End extension: each segment's ends moved outward along its line while the image shows the same
// edge there and the DF has a line there. An addition of this project, not part of the DeepLSD
// reference (docs/refine.md, "End extension").
//
// Why: LSD grows a segment's region over the pixels of the surrogate gradient whose DF is under
// r - grad_thresh (1.25 px by default, narrower than the reference's 2 px so that close parallel
// edges stay apart). Where the model is unsure of a line, e.g. along a faint edge, its DF sits
// just under that band and rises above it some pixels before each corner, so the segment ends
// there: a 64 px side of a 10-grey-level square came out 49-60 px long. Along the segment's own
// line, a wider band cannot join parallel edges, and the image measures the edge directly.
// On the development benchmark the ends become repeatable: Struct-LE@50 falls by a quarter, the
// orthogonal metrics move by 0.005 at most (docs/refine.md "End extension").
//
// Per segment (ends p1, p2, direction u, normal n, length L), on the image blurred as for the
// gradient fit and the validation:
//  1. g(q): the central-difference gradient, bilinear between pixels; the edge's strength at q is
//     e(q) = s n . g(q), s the segment's polarity (the sign of the sum of n . g over its pixels);
//     its reference strength is the median e over the segment, at 1 px steps.
//  2. From each end, in steps of `step` px outward, a point q is on the edge when
//     e(q) >= min_fraction * reference, the gradient lies within max_angle_deg of n
//     (|u . g| <= tan(max_angle_deg) e(q); LSD's 22.5 deg alignment tolerance, so that the next
//     side's gradient stops the walk at a corner), and the DF at q is under max_df. The end moves
//     to the last such point before the first that is not, at most max_extension * L from where
//     it was.
//  3. A segment whose reference strength is under min_gradient (grey levels per px), or shorter
//     than 2 px, is kept as it is.
//
// Thread safety: stateless.
#pragma once

#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::refine {

struct ExtendOptions {
  double step = 0.5;            // px between the points tested
  double min_fraction = 0.5;    // of the segment's median edge strength
  double max_angle_deg = 22.5;  // between the gradient and the segment's normal
  // px: the DF must stay under this. Wider than the reference's 2 px band: at the corners of the
  // 10-level square the bundled model's DF reaches 2.1-2.4 px a pixel or two before the corner.
  double max_df = 2.5;
  double max_extension = 0.25;  // of the segment's length, per end
  double min_gradient = 1.0;    // grey levels per px: weaker segments are not extended
  void validate() const;        // throws Error(Usage)
};

struct ExtendResult {
  Segments lines;              // same order, count and endpoint order as the input
  std::vector<double> gained;  // px added to each segment (both ends)
};

// `blurred`: the image blurred by the detector's validation / fit sigma, pixel-centre frame (as
// the segments); `df`: the DF of the same size, in which a point (x, y) of the segments lies at
// (x + df_offset, y + df_offset) (LineOptions::frame_offset). Throws Error(Usage) for bad options
// or sizes, Error(Input) for non-finite segments.
ExtendResult extend_ends(ImageView<const float> blurred, ImageView<const float> df, double df_offset,
                         const Segments& segs, const ExtendOptions& opt = {});

}  // namespace dlsd::refine
