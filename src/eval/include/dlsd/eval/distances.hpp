// Segment-to-segment distances of the reference evaluation (deeplsd-facts.md 8.3), as dense
// matrices: rows = segments of `a`, columns = segments of `b`.
#pragma once

#include <Eigen/Core>

#include "dlsd/segment.hpp"

namespace dlsd::eval {

using Matrix = Eigen::MatrixXd;

// Structural: min(|a0-b0| + |a1-b1|, |a0-b1| + |a1-b0|) / 2.
Matrix structural_distance(const Segments& a, const Segments& b);

// Overlap of the projection of b's endpoints onto a, in units of |a| and clamped to [0, 1]
// (entry (i, j) = overlap of b_j on a_i).
Matrix overlap_on_first(const Segments& a, const Segments& b);

// Orthogonal (`get_orth_line_dist`, mode 'min'): half the sum of the four endpoint-to-infinite-
// line distances; where min(overlap(b on a), overlap(a on b)) < min_overlap the entry is set to
// the maximum of the whole matrix.
Matrix orthogonal_distance(const Segments& a, const Segments& b, double min_overlap = 0.5);

// Symmetric overlap (overlap(b on a) + overlap(a on b)) / 2.
Matrix symmetric_overlap(const Segments& a, const Segments& b);

// Per pair, with the same arithmetic as the matrices above.
double pair_symmetric_overlap(const Segment& a, const Segment& b);
double pair_angle(const Segment& a, const Segment& b);

// Unoriented angle in [0, pi/2] with the reference's direction normalisation dir / (|dir| + 1e-8).
Matrix angular_distance(const Segments& a, const Segments& b);

}  // namespace dlsd::eval
