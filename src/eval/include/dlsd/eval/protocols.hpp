// Evaluation protocols: where image pairs with a known homography come from.
//  - synthetic: any image folder; image 1 = warpPerspective(image 0, H) (bilinear, zero border)
//    with H from the reference sampler (facts 5.1) drawn with a seeded RNG per image, then a
//    photometric variant applied to image 1 (clean, illumination, dark-noisy).
//  - hpatches: sequence folders with 1.ppm .. 6.ppm and H_1_2 .. H_1_6 -> pairs (1, k).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dlsd/eval/geometry.hpp"
#include "dlsd/image.hpp"

namespace dlsd::eval {

enum class Photometric { Clean, Illumination, DarkNoisy };
const char* to_string(Photometric p);
Photometric parse_photometric(const std::string& s);  // throws Error(Usage)

// Deterministic in (image, variant, rng state):
//  illumination: gamma U(0.6, 1.6), contrast U(0.6, 1.3) about mid grey, gain ramping linearly
//    across the image between two draws of U(0.6, 1.4) (uneven lighting);
//  dark-noisy: darkening x U(0.12, 0.25), shot noise (variance 0.6 x signal, in grey levels) and
//    read noise (sigma 1.5), 8-bit quantisation, digital gain back to half the original level,
//    JPEG at quality 60 (a stand-in for night images).
Image<std::uint8_t> apply_photometric(const Image<std::uint8_t>& img, Photometric p, std::uint64_t seed);

// One pair to evaluate (materialised lazily by load_pair).
struct PairSpec {
  std::string name;           // unique key, also the stem of exported / precomputed segment files
  std::string image0;         // path
  std::string image1;         // path; empty = synthetic warp of image0
  Mat3 H = Mat3::Identity();  // image 0 -> image 1 (for synthetic pairs drawn in load_pair)
  Photometric variant = Photometric::Clean;
  std::uint64_t seed = 0;  // synthetic: homography and photometric draws
  double min_length = 0;   // segments of length <= this are dropped before the metrics
  int max_side = 0;        // hpatches: longer side capped (INTER_AREA), 0 = none
};

struct EvalPair {
  std::string name;
  Image<std::uint8_t> img0, img1;
  Mat3 H;  // image 0 -> image 1 in the pixels of the loaded (possibly resized) images
  double min_length = 0;
};

// Synthetic pairs for every image of `images` x every variant. The homography of an image is the
// same for all variants (seed = hash of seed and image index).
std::vector<PairSpec> synthetic_pairs(const std::vector<std::string>& images,
                                      const std::vector<Photometric>& variants, std::uint64_t seed);
// HPatches layout under root (sequence folders sorted); pairs (1, k), k = 2..6, min_length 20,
// longer side capped at max_side (the reference: 1200).
std::vector<PairSpec> hpatches_pairs(const std::string& root, int max_side = 1200);
bool is_hpatches_layout(const std::string& root);

// Reads / synthesises the images. Throws dlsd::Error(Input) for unreadable files.
EvalPair load_pair(const PairSpec& spec);

// Image files of a folder (jpg jpeg png ppm pgm bmp tif tiff), sorted; not recursive.
std::vector<std::string> list_images(const std::string& dir);

}  // namespace dlsd::eval
