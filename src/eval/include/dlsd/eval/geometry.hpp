// Homography warping of segments and the reference's restriction of two line sets to the area
// both images see (deeplsd-facts.md 8.2; `get_common_lines`, `clip_line_to_boundaries`).
//
// Segments are (x, y) = (column, row) with integer coordinates at pixel centres; H maps image 0
// to image 1 in (x, y, 1): p1 ~ H p0 (OpenCV warpPerspective convention).
#pragma once

#include <Eigen/Dense>
#include <vector>

#include "dlsd/segment.hpp"

namespace dlsd::eval {

using Mat3 = Eigen::Matrix3d;
using Vec3 = Eigen::Vector3d;

struct ImageSize {
  int width = 0, height = 0;
};

// p -> H p / (H p)_z for both endpoints (no check of the sign of w: the reference has none).
Point2 warp_point(const Mat3& H, Point2 p);
Segment warp_segment(const Mat3& H, const Segment& s);
Segments warp_segments(const Mat3& H, const Segments& s);

// Clips `s` to [0, W-1] x [0, H-1] exactly like the reference: four steps in the order
// y >= 0, y <= H-1, x >= 0, x <= W-1, upper bounds by mirroring u -> (size-1) - u; an endpoint
// outside a bound moves along the line to it (denominator 0 replaced by 1e-6). Returns false if
// both endpoints were outside one bound, or if the clipped length is < min_len.
bool clip_segment(Segment& s, ImageSize size, double min_len = 10.0);

// Both sets restricted to the common area and expressed in image-0 coordinates, in input order.
struct CommonLines {
  Segments lines0, lines1;
  std::vector<int> index0, index1;  // row of each kept line in the input sets
};

// Facts 8.2: lines0 -> H -> clip -> H^-1; lines1 -> H^-1 -> clip. Both clips use size0.
CommonLines common_lines(const Segments& lines0, const Segments& lines1, const Mat3& H, ImageSize size0,
                         double min_len = 10.0);

// Validates a homography (finite, invertible); throws dlsd::Error(Usage) naming `what`.
void check_homography(const Mat3& H, const char* what);

}  // namespace dlsd::eval
