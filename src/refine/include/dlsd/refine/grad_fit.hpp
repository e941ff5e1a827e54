// Sub-pixel line fit to the image's own gradient: an addition of this project, not part of the
// DeepLSD reference (docs/refine.md, "Gradient fit").
//
// Why: the network's DF places a line within about 0.1-0.15 px of the edge, and that error
// depends on the image content, so it changes between two views of a scene (the clean-pair
// localization error of DeepLSD is ~1.5x that of LSD, which reads the real gradient). Where the
// image shows the edge clearly, the image gradient locates it better; where the image is dark or
// noisy, the DF is the better witness. This fit measures the edge in the image and fuses the
// measurement with the current line by its own uncertainty, so it moves lines on clean images
// and leaves them almost alone where the gradient is noise.
//
// Per segment (centre c, direction u, normal n, length L):
//  1. g = n . grad(G_sigma * I), signed by the segment's polarity (the sign of the sum of g on
//     the line). Along each pixel column (a line closer to horizontal) or row (closer to
//     vertical) that crosses the segment at least end_margin from its ends, the pixel of largest
//     g within `search` px (normal distance) of the line is the edge; a Gaussian (log-parabola)
//     through it and its two neighbours in that column gives the sub-pixel crossing p_k. Pixels
//     are read where they are, with no interpolation, so the crossing has no phase bias
//     (Devernay's sub-pixel edge idea, restricted to one known line).
//  2. Offsets o_k = n . (p_k - c) at t_k = u . (p_k - c) are fitted by o = a + b t (IRLS, Huber
//     weights at `huber` px). Residual variance s2 = sum w r^2 / (sum w - 2).
//  3. Fusion (a Gaussian posterior): with the prior a ~ N(0, prior_sigma^2), b L/2 ~ N(0,
//     prior_sigma^2) (the current line, each end known to about prior_sigma px) and the data
//     information X^T W X / s2, (a, b) = (P + X^T W X / s2)^-1 X^T W o / s2.
//  4. A fit with fewer than min_crossings crossings (or under min_crossing_fraction of the
//     columns), or one that moves the line by more than max_shift px or turns it by more than
//     max_turn_deg, is rejected and the segment is kept.
// Known bias: a stronger parallel edge a few px away adds its gradient tail to the profile and
// pulls the crossings towards it (4 px away with 3.3x the contrast: ~0.2 px; 6 px: < 0.05 px;
// tests/refine/test_grad_fit.cpp). The DF has the same neighbour problem.
//
// Thread safety: stateless; any number of threads may call it.
#pragma once

#include <cstdint>
#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::refine {

// Defaults chosen with the bundled model on the first 20 York Urban val images (Orth-LE@50 of
// `deeplsd`, clean / dark-noisy; without this fit 0.138 / 0.580, LSD 0.091 / 0.549), as
// sigma/search/prior_sigma/huber: 1/1.5/0.1/0.3 0.100/0.495, 1/1.5/0.2/0.3 0.102/0.490,
// 1/1.5/0.5/0.3 0.103/0.493, 1.5/1.5/0.2/0.3 0.151/0.540, 0.5/1.5/0.2/0.3 0.080/0.526,
// 0/1.5/0.2/0.3 0.085/0.548, 0.7/1.0/0.2/0.3 0.084/0.497, 0.7/1.5/0.05/0.3 0.088/0.496,
// 0.85/1.5/0.1/0.3 0.090/0.499, 0.7/1.5/0.1/0.3 0.084/0.480, 0.7/1.5/0.1/0.15 0.081/0.481.
struct GradFitOptions {
  double sigma = 0.7;                  // px: Gaussian smoothing of the image before the gradient (0 = none)
  double search = 1.5;                 // px: the edge is looked for this far from the line (normal distance)
  double end_margin = 2.0;             // px kept free at each end
  double huber = 0.15;                 // px: crossings further than this from the fit are down-weighted
  double prior_sigma = 0.1;            // px: how well the current line is known at each end (fusion prior)
  int iterations = 2;                  // re-measure around the updated line this many times
  int min_crossings = 6;               // fewer crossings: keep the segment
  double min_crossing_fraction = 0.5;  // ... or fewer than this fraction of the columns
  double max_shift = 1.0;              // px at the centre
  double max_turn_deg = 3.0;           // degrees
  void validate() const;               // throws Error(Usage)
};

// Components of grad(G_sigma * I) by central differences (one-sided at the border), in grey
// levels per pixel, as planes (tests and callers that keep them; detection reads them from the
// blurred image instead, fit_to_blurred_image).
struct ImageGradient {
  Image<float> gx, gy;
};
ImageGradient smoothed_gradient(ImageView<const std::uint8_t> gray, double sigma);

struct GradFitResult {
  Segments lines;         // same order and count as the input; endpoint order kept
  std::vector<char> fit;  // 1 where the fit moved the segment, 0 where it was kept
};

// Throws Error(Usage) for bad options or an empty gradient, Error(Input) for non-finite segments.
GradFitResult fit_to_image_gradient(const ImageGradient& g, const Segments& segs,
                                    const GradFitOptions& opt = {});
// The same fit on an image already blurred by opt.sigma (gaussian_blur(gray, opt.sigma), e.g.
// the detector's frame): the central differences of smoothed_gradient are computed where the
// segments read them, so no gradient plane is made (same result as the planes).
GradFitResult fit_to_blurred_image(ImageView<const float> blurred, const Segments& segs,
                                   const GradFitOptions& opt = {});
// Convenience: gaussian_blur(gray, opt.sigma), then fit_to_blurred_image.
GradFitResult fit_to_image_gradient(ImageView<const std::uint8_t> gray, const Segments& segs,
                                    const GradFitOptions& opt = {});

}  // namespace dlsd::refine
