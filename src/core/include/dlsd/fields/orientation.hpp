// Orientation of DeepLSD's angle field by the real image gradient, shared by detection (the
// surrogate gradient and the inlier filter) and refinement (deeplsd-facts.md 3.2 and 7.1).
//
// The network's AF gives the direction of the nearest line modulo pi; LSD and the refiner need an
// oriented level-line angle in [0, 2 pi), which the reference takes from the sign of the image
// gradient (`preprocess_angle`, `compute_image_grad` with ksize 7).
#pragma once

#include <cstdint>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::fields {

// preprocess_angle(AF - pi/2, compute_image_grad(gray)): the network AF (line direction in
// [0, pi)) oriented by the sign of the image gradient, as the level-line angle in [0, 2 pi).
// The image gradient is the reference's: cv::GaussianBlur 7x7, sigma 1, on the uint8 image
// (result kept uint8, as OpenCV rounds it), then backward 2x2 differences
// dx(r,c) = [(B(r,c) - B(r,c-1)) + (B(r-1,c) - B(r-1,c-1))] / 2 (row 0 uses the first term only,
// column 0 has dx = 0; dy symmetric), angle atan2(dy, dx). The direction g = AF - pi/2 mod pi is
// kept when strictly closer to that angle than g - pi. One pass: the blur is the only plane
// besides the result. With `mask`, row 0 and column 0 are set to -1024 (NOTDEF).
Image<float> oriented_level_angle(ImageView<const float> af, ImageView<const std::uint8_t> gray, bool mask);
// The same with the instruction set of the vectorized decision chosen by the caller (avx2: the
// AVX2 build, which the CPU must have; else the baseline build). The function above picks AVX2
// when the CPU has it; both give the same bits (test_orientation).
Image<float> oriented_level_angle(ImageView<const float> af, ImageView<const std::uint8_t> gray, bool mask,
                                  bool avx2);

// get_line_orientation (facts 3.2 step 5): orientation in [-pi, pi) of a segment given the
// oriented field O ([0, 2 pi)), from the circular mean of O at 10 nearest-neighbour samples.
double line_orientation(const Segment& s, ImageView<const float> oriented);

// The reference's nearest-neighbour read: np.round (half to even), clipped to the image.
float read_nearest(ImageView<const float> img, double x, double y);

}  // namespace dlsd::fields
