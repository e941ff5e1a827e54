// Separable Gaussian blur of an 8-bit image to float: the image whose gradient validates
// segments in detection (LineOptions::nfa_sigma) and that the gradient fit of refinement reads
// (GradFitOptions::sigma); the detector's frame makes it once per image. No dependencies
// (src/core/gaussian_blur.cpp, in dlsd_core).
#pragma once

#include <cstdint>

#include "dlsd/image.hpp"

namespace dlsd {

// Kernel exp(-i^2 / (2 sigma^2)) on |i| <= max(1, ceil(3 sigma)), normalized to sum 1; borders
// replicated; taps summed in increasing i (first along x, then along y). sigma <= 0 returns the
// image converted to float, unchanged. The result is the only full-size plane: rows filtered
// along x live in a ring of 2R + 1 rows, and each pass runs across a row (vectorizable) while
// keeping every pixel's own order of additions. Compiled for AVX2 and for the baseline (the
// same float multiplies and adds, never fused: the same bits), picked at load time.
Image<float> gaussian_blur(ImageView<const std::uint8_t> gray, double sigma);

// What gaussian_blur(., sigma) leaves of a unit step between two columns (or rows): the largest
// difference of adjacent output pixels, which is the kernel's central tap (about 0.50 at sigma
// 0.8); 1 for sigma <= 0. A 2x2 gradient on the blur is that fraction of the raw image's.
double gaussian_step_gain(double sigma);

}  // namespace dlsd
