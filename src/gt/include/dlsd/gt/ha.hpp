// Homography adaptation (facts 5.2, 5.3): the offline pseudo ground truth of DeepLSD.
// For warps i = 0..N-1 (H_0 = identity, the others from sample_homography): warp the image,
// detect segments, map them back by H_i^-1, rasterize DF/AF in the original frame, and keep
// the mask of the pixels warp i saw (nearest warp of ones, eroded by an elliptical
// 2*border_margin structuring element, image border not eroded). Aggregate per pixel with the
// median over the warps that saw it: DF plain, AF with the circular trick of facts 5.3.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "dlsd/gt/homography.hpp"
#include "dlsd/gt/rasterize.hpp"
#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::gt {

// A line detector on an 8-bit gray image; returns segments in that image's pixel coordinates
// (integer pixel centres).
using Detector = std::function<Segments(ImageView<const std::uint8_t>)>;

// The reference's detector: LSD as pytlsd with its defaults (scale 0.8, sigma_scale 0.6, no
// density refinement, no +0.5 shift; facts 4.1, 5.2 step 2). Uses dlsd_lsd when it is built
// in, otherwise OpenCV's LSD with the same parameters (see docs/gt.md).
Detector default_detector();
// Which implementation default_detector() uses ("dlsd_lsd" or "opencv").
const char* default_detector_name();
// OpenCV's LSD (IPOL 1.6 code) at the same parameters, refinement off, its +0.5 removed:
// always available, for comparison and as the fallback.
Detector opencv_detector();

struct HaOptions {
  int num_warps = 100;     // N, including the identity (reference default)
  int border_margin = 3;   // erosion of each warp's valid mask (ellipse of 2 * margin)
  int min_counts = 5;      // hits > min_counts marks a line pixel (reference bg_mask rule)
  float max_dist = 16.0f;  // DF computed up to this (>= r = 5 so that warps of the GT stay exact)
  AngleMode angle = AngleMode::OffsetNormal;  // the reference's angle (see rasterize.hpp)
  std::uint64_t seed = 0;                     // homographies are drawn from mt19937_64(seed), in warp order
  int threads = 0;                            // 0 = std::thread::hardware_concurrency()
  HomographyParams homography;
};

struct GtFields {
  Image<float> df;            // median distance, <= max_dist
  Image<float> af;            // circular median angle in [0, pi)
  Image<std::uint8_t> count;  // warps that saw the pixel (saturates at 255)
  Image<std::uint8_t> hits;   // warps with DF < 1 among those (the reference's "raster")
  float max_dist = 16.0f;
};

// Draws the N homographies (H_0 = identity) for an image of that size.
std::vector<Homography> sample_warps(int width, int height, const HaOptions& opt);

// Aggregation only: segs[i] are warp i's segments already in the ORIGINAL image frame, Hs[i]
// the homography that produced warp i. Exposed for tests and other detectors.
GtFields aggregate(const std::vector<Segments>& segs, const std::vector<Homography>& Hs, int width,
                   int height, const HaOptions& opt);

// The whole pipeline. Warps and detections run on opt.threads threads.
GtFields homography_adaptation(ImageView<const std::uint8_t> image, const Detector& detect,
                               const HaOptions& opt);

// Circular median of angles in [0, pi) with weights 0/1 (facts 5.3): if the mean of
// min(a, pi - a) is < 0.3, angles > pi/2 are shifted by -pi before the median; result mod pi.
// `a` is reordered. Empty input returns 0.
float circular_median(std::vector<float>& a);
// numpy median (mean of the two middle values for an even count); `v` is reordered.
float median(std::vector<float>& v);

}  // namespace dlsd::gt
