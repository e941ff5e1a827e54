// Synthetic Manhattan-world scenes with exact vanishing points (issue 23): axis-aligned boxes
// with windows, seen by a pinhole camera under a random rotation, with random quadrilaterals in
// front as clutter (edges that point at no VP), rendered with area-coverage anti-aliasing, a
// blur of 0.6 px and Gaussian noise of 3 grey levels. Written in the York Urban layout, so that `deeplsd
// eval DIR` scores every detector's VPs on them exactly as on York Urban (docs/eval.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dlsd/eval/vp_metrics.hpp"
#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::eval {

struct ManhattanScene {
  Image<std::uint8_t> image;
  Intrinsics K;
  std::vector<Vec3> dirs;   // the 3 directions, York Urban convention (image VP = K diag(1,-1,1) d)
  Segments lines;           // projected box edges (possibly occluded), input pixels
  std::vector<int> labels;  // 1..3: the direction of each line
};

// One scene of w x h pixels, reproducible from the seed.
ManhattanScene make_manhattan_scene(int w, int h, std::uint64_t seed);

// Writes scenes seed, seed + 1, ... (count) as <dir>/images/mNNNN.jpg (quality 95),
// gt/mNNNN_lines.txt, gt/mNNNN_GroundTruthVP_CamParams.txt and camera.txt (one camera: the
// focal length and principal point are fixed, the rotation and boxes vary). Throws Error(Input)
// when dir cannot be written.
void write_manhattan_set(const std::string& dir, int count, std::uint64_t seed, int w = 640, int h = 480);

}  // namespace dlsd::eval
