// Exactly labelled synthetic training scenes (issue 23): polygons, stripes and checkerboards at
// many scales, rendered with area-coverage anti-aliasing (gt::paint_convex_polygons), blurred
// and noisy, with DF/AF rasterized from the very edges that were drawn. `deeplsd train
// --synthetic F` draws this fraction of its examples from here instead of the pseudo ground
// truth; the homographic and photometric augmentations apply to both alike.
#pragma once

#include <cstdint>
#include <random>

#include "dlsd/segment.hpp"
#include "dlsd/train/augment.hpp"

namespace dlsd::train {

enum class SyntheticKind { Polygons, Stripes, Checkerboard };

struct SyntheticScene {
  Example example;  // image (blurred, noisy), DF clipped at max_dist, AF in [0, pi), valid = 1
  Segments edges;   // the drawn edges (some may extend beyond the image)
  SyntheticKind kind;
};

// A size x size scene; the kind, scale, contrast, blur (0-1.5 px) and noise (0-8 grey levels)
// are drawn from rng.
SyntheticScene synthetic_scene(int size, float max_dist, std::mt19937_64& rng);

}  // namespace dlsd::train
