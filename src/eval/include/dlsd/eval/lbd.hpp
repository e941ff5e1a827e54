// Line descriptors and matching for the homography-estimation metric: OpenCV contrib's LBD
// (cv::line_descriptor::BinaryDescriptor, 256-bit binary descriptors) computed on KeyLines built
// from our segments, matched by mutual nearest neighbour in Hamming distance.
//
// The reference uses pytlbd's multi-scale LBD with a pairwise-geometry matcher (facts 8.5); this
// is a simpler stand-in, so H-estimation scores are comparable between our detectors but not
// to the paper's numbers.
#pragma once

#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::eval {

// One 32-byte descriptor per segment (row k = segment k).
struct LineDescriptors {
  std::vector<std::array<std::uint8_t, 32>> rows;
};

LineDescriptors lbd_describe(ImageView<const std::uint8_t> image, const Segments& segs);

// Mutual nearest neighbours (a -> b and b -> a agree) with Hamming distance <= max_distance.
std::vector<std::pair<int, int>> match_descriptors(const LineDescriptors& a, const LineDescriptors& b,
                                                   int max_distance = 256);

}  // namespace dlsd::eval
