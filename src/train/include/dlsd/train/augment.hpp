// Training-time augmentation (deeplsd-facts.md 6.1-6.2): resize + random crop, homographic warp
// of image and fields together, and photometric changes of the image.
#pragma once

#include <cstdint>
#include <random>

#include "dlsd/image.hpp"

namespace dlsd::train {

// One training example at crop size: image in [0, 255], DF in px, AF in [0, pi), valid 0/1.
struct Example {
  Image<std::uint8_t> image;
  Image<float> df, af;
  Image<std::uint8_t> valid;
};

struct AugmentOptions {
  int crop = 256;                 // square crop side
  double max_upscale = 1.3;       // the short side is resized to crop * U[1, max_upscale]
  bool homographic = true;        // facts 6.2.1
  bool photometric = true;        // facts 6.2.2
  int max_primitives = 6;         // n_used = randint(0, max_primitives + 1)
  bool extra_dark_noise = true;   // also gamma/darkening, Poisson noise, JPEG (not in the reference)
  float max_dist = 16.0f;         // DF clip of the GT
};

// Resize (INTER_AREA when shrinking, INTER_LINEAR otherwise; DF x scale, AF and valid nearest)
// so that the short side covers the crop, then a random crop. Throws Error(Input) when the
// fields and image sizes differ.
Example resize_and_crop(ImageView<const std::uint8_t> image, ImageView<const float> df, ImageView<const float> af,
                        const AugmentOptions& opt, std::mt19937_64& rng);

// Warps image (bilinear, zero border) and fields (gt::warp_fields) by a random homography of the
// reference's sampler; valid &= the warp's valid mask.
void homographic_augment(Example& ex, const AugmentOptions& opt, std::mt19937_64& rng);

// 0..max_primitives distinct primitives in random order among brightness, contrast, speckle
// noise, Gaussian noise, shade, motion blur (+ gamma/darkening, Poisson noise, JPEG when
// extra_dark_noise), on the uint8 image.
void photometric_augment(Image<std::uint8_t>& img, const AugmentOptions& opt, std::mt19937_64& rng);

// The whole chain.
Example make_example(ImageView<const std::uint8_t> image, ImageView<const float> df, ImageView<const float> af,
                     const AugmentOptions& opt, std::mt19937_64& rng);

}  // namespace dlsd::train
