// Rasterizing segments into a distance field (DF) and an angle field (AF): the one shared
// implementation used by the pseudo-ground-truth generator, the trainer and the detector /
// refinement tests (docs/gt.md, facts section 5.2 step 4).
//
// Conventions:
//  - Pixel (x, y) is column x, row y, y down; the value of pixel (x, y) is the one at the point
//    (x, y) itself, i.e. pixel centres sit at INTEGER coordinates (the convention of the
//    reference's CUDA op and of pytlsd's output, facts 4.4 point 5).
//  - DF(p) = exact Euclidean distance from p to the closest point of the closest segment
//    (projection clamped to the segment), in pixels. Ties: the segment listed first wins.
//  - AF(p) in [0, pi): AngleMode::Segment gives that segment's direction atan2(dy, dx) mod pi;
//    AngleMode::OffsetNormal gives the reference's value, the direction perpendicular to the
//    offset (closest - p), mod(atan2(oy, ox) + pi/2, pi). The two agree beside the segment and
//    differ only beyond its endpoints. Where the offset is 0 (p on the segment) OffsetNormal
//    falls back to the segment angle (the reference gives pi/2 there: a quirk we do not copy).
//  - With max_dist = r > 0 only pixels closer than r are computed (capsule culling, cost
//    ~ sum over segments of (length + 2r) * 2r); every other pixel gets DF = r, AF = 0 and
//    index -1. An empty segment list gives DF = r everywhere (the reference gives 0: a quirk).
#pragma once

#include <cstdint>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::gt {

enum class AngleMode { Segment, OffsetNormal };

struct RasterOptions {
  // r: distances are computed up to r, larger ones are reported as r. <= 0 or +inf means
  // unbounded (every pixel against every segment: O(W * H * N), for tests and small inputs).
  double max_dist = 0;
  AngleMode angle = AngleMode::Segment;
};

struct Raster {
  Image<float> df;            // distance in pixels, <= max_dist
  Image<float> af;            // angle in [0, pi)
  Image<std::int32_t> index;  // closest segment, -1 where none is within max_dist
};

// Throws dlsd::Error(Usage) for a non-positive size or a NaN max_dist, Error(Input) for a
// segment with a non-finite coordinate.
Raster rasterize(const Segments& segs, int width, int height, const RasterOptions& opt = {});

// The same for rows [y0, y1) only, into caller buffers of (y1 - y0) rows of `width` values
// (contiguous); `index` may be null. Used to process images in bands with little memory.
void rasterize_rows(const Segments& segs, int width, int height, int y0, int y1, const RasterOptions& opt,
                    float* df, float* af, std::int32_t* index);

// Angle a (radians, any range) reduced to [0, pi) in float (never returns pi itself).
float angle_mod_pi(double a);

}  // namespace dlsd::gt
