// DF/AF -> segments: the CPU half of DeepLSD detection (deeplsd-facts.md 3.2 steps 1-6).
// Knows nothing of the network or of Vulkan: it works on fields from any source (the UNet, the
// pseudo ground truth, a rasterizer).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::detector {

enum class Filtering {
  Off,
  Normal,  // DF < 1.5 px and angle within pi/9 (20 deg) at > 50 % of 50 samples
  Strict,  // DF < 1.0 px and angle within pi/12 (15 deg)
};
Filtering parse_filtering(const std::string& s);  // "off" | "normal" | "strict"
const char* to_string(Filtering f);

// Which segments a cap on their number (DetectorOptions::max_lines) keeps.
enum class Rank {
  Score,   // the highest scores (-log10 NFA of the final segment)
  Length,  // the longest (as LIMAP's take_longest_k)
};
Rank parse_rank(const std::string& s);  // "score" | "length"

struct LineOptions {
  // Surrogate magnitude r - DF below this is undefined: pixels farther than r - grad_thresh from
  // a line (1.25 px) do not take part in region growing. The reference uses 3 (DF > 2 px, facts
  // 3.2 step 3); the narrower band localizes our model's segments better (docs/detect.md,
  // "Gradient threshold", measured on training images).
  double grad_thresh = 3.75;
  bool grad_nfa = true;  // validate segments against the real image gradient (off: night/fog/blur)
  // Gaussian sigma (px) of the blur applied to the image before its gradient validates segments
  // (grad_nfa). 0 is the reference (the raw image, facts 4.3). The default follows LSD's own
  // anti-aliasing (sigma_scale / scale = 0.6 / 0.8 = 0.75), rounded up to 0.8; docs/detect.md
  // has the measurements that chose it.
  double nfa_sigma = 0.8;
  Filtering filtering = Filtering::Normal;
  double r = 5.0;  // line neighbourhood: the DF saturation of the model (5 px)
  // Throws dlsd::Error(Usage) for NaN or out-of-range values.
  void validate() const;
};

struct FieldLines {
  Segments lines;                          // pixel centres at integer coordinates (docs/detect.md)
  std::vector<double> nfa;                 // -log10(NFA) from LSD (the score)
  std::vector<double> widths, precisions;  // LSD's rectangle of each line (width px, p), for rescore
  std::vector<double> inlier_fraction;     // of the DF/AF filter (1 when the filter is off)
  int lsd_count = 0;                       // segments before filtering
  Image<float> oriented;  // AF oriented by the image gradient, unmasked, [0, 2 pi): for refinement
  // What LSD validated the lines on (for rescore): the surrogate gradient and the (blurred)
  // image whose gradient the NFA counts with grad_nfa.
  Image<float> magnitude, angle, nfa_image;
  double ms_gradient = 0, ms_lsd = 0, ms_filter = 0;  // stage times
};

// The surrogate gradient (facts 3.2 steps 1-3): magnitude max(r - DF, 0); angle = AF - pi/2
// oriented by the image gradient, as a level-line angle in [0, 2 pi); kNotDef (-1024) where the
// magnitude is below grad_thresh and on row 0 / column 0.
struct SurrogateGradient {
  Image<float> magnitude;
  Image<float> angle;
};
SurrogateGradient surrogate_gradient(ImageView<const std::uint8_t> gray, ImageView<const float> df,
                                     ImageView<const float> af, const LineOptions& opt);
// The same from the unmasked oriented field (fields::oriented_level_angle(af, gray, false)), so
// that detection computes the 7x7 blur and atan2 once per image for all its stages.
SurrogateGradient surrogate_gradient(ImageView<const float> df, ImageView<const float> oriented,
                                     const LineOptions& opt);

// Fraction of the 50 samples of `s` that are DF/AF inliers (facts 3.2 step 5), given the
// oriented field O (no mask) in [0, 2 pi).
double inlier_fraction(const Segment& s, ImageView<const float> df, ImageView<const float> oriented,
                       Filtering mode);

// The score of segments moved after detection (fits, refinement): -log10(NFA) of each one's
// rectangle (the width and precision LSD gave line i of `fl`; segs[i] replaces fl.lines[i], in
// the fields' pixel coordinates), counted on the gradient that validated the detection (the
// blurred image's with grad_nfa, else the surrogate's): lsd::rescore. On fl.lines it returns
// fl.nfa.
std::vector<double> rescore(const FieldLines& fl, const Segments& segs, const LineOptions& opt);

// Steps 1-5: surrogate gradient, LSD in DeepLSD mode, inlier filter.
FieldLines lines_from_fields(ImageView<const std::uint8_t> gray, ImageView<const float> df,
                             ImageView<const float> af, const LineOptions& opt);

}  // namespace dlsd::detector
