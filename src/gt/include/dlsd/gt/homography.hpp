// Random homographies with the reference's sampler (facts 5.1) and warps of images, segments
// and DF/AF fields by a homography (facts 5.4).
//
// H maps a point p of the source image to H p of the warped image, acting on (x, y, 1) with
// x = column, y = row and pixel centres at integer coordinates: warped(H p) = source(p), the
// convention of cv::warpPerspective(src, H).
#pragma once

#include <Eigen/Dense>  // Homography::inverse() for users
#include <cstdint>
#include <random>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::gt {

using Homography = Eigen::Matrix3d;

// The reference's parameters (HA script, training augmentation and evaluation warps alike).
struct HomographyParams {
  bool perspective = true, scaling = true, rotation = true, translation = true;
  int n_scales = 5;
  int n_angles = 25;
  double scaling_amplitude = 0.2;
  double perspective_amplitude_x = 0.2;
  double perspective_amplitude_y = 0.2;
  double patch_ratio = 0.85;
  double max_angle = 1.57;
  bool allow_artifacts = true;
  double translation_overflow = 0.0;
};

// Draws one homography for a width x height image (facts 5.1, same draw order; the random
// numbers differ from numpy's, the distribution is the same, including the reference's
// quirks: scale candidate 1 is eligible and the 5th random scale never is; angle 0 is
// eligible and +max_angle never is). Throws Error(Usage) for bad sizes or parameters.
Homography sample_homography(int width, int height, std::mt19937_64& rng, const HomographyParams& p = {});

// H p (with the division by w; w is written to *w_out when given). Returns false when p maps to
// the line at infinity (w ~ 0). A negative w is a valid projective point (as for OpenCV).
bool apply(const Homography& H, double x, double y, double& ox, double& oy, double* w_out = nullptr);

// Endpoints mapped by H. A segment whose endpoints have opposite signs of w crosses the line
// at infinity (its image is not a segment) and is dropped, as is one with an endpoint at infinity.
Segments warp_segments(const Segments& segs, const Homography& H);

enum class Border { Replicate, Zero };

// out(H p) = in(p), bilinear, out size out_w x out_h.
Image<std::uint8_t> warp_image(ImageView<const std::uint8_t> in, const Homography& H, int out_w, int out_h,
                               Border border = Border::Replicate);
Image<float> warp_image(ImageView<const float> in, const Homography& H, int out_w, int out_h,
                        Border border = Border::Replicate);
// Mutable views would be ambiguous between the two overloads above.
inline Image<std::uint8_t> warp_image(ImageView<std::uint8_t> in, const Homography& H, int out_w, int out_h,
                                      Border border = Border::Replicate) {
  return warp_image(ImageView<const std::uint8_t>(in), H, out_w, out_h, border);
}
inline Image<float> warp_image(ImageView<float> in, const Homography& H, int out_w, int out_h,
                               Border border = Border::Replicate) {
  return warp_image(ImageView<const float>(in), H, out_w, out_h, border);
}

// 1 where the destination pixel q has its source H^-1 q inside the input (nearest rounding, as
// cv::warpPerspective(ones, H, INTER_NEAREST)), 0 elsewhere.
Image<std::uint8_t> warp_valid_mask(int in_w, int in_h, const Homography& H, int out_w, int out_h);

// Warps a DF/AF pair (AF = line direction in [0, pi)) by H for augmentation (facts 5.4):
//  - DF: bilinear resample, multiplied by the local scale of distances across the line,
//    s = |det J| / |J u| (J = Jacobian of H at the source point, u = (cos a, sin a)). This is
//    the first-order form of the reference's |H closest - H p| / |closest - p|; it needs no
//    closest-point field. Source values >= max_dist (clipped: true distance unknown) stay
//    max_dist; results are clipped to max_dist.
//  - AF: nearest resample of a, then the direction of J u, mod pi.
//  - valid: as warp_valid_mask. Outside it DF = max_dist and AF = 0.
struct WarpedFields {
  Image<float> df, af;
  Image<std::uint8_t> valid;
};
WarpedFields warp_fields(ImageView<const float> df, ImageView<const float> af, const Homography& H, int out_w,
                         int out_h, float max_dist);

}  // namespace dlsd::gt
