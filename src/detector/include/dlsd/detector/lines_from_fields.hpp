// DF/AF -> segments: the CPU half of DeepLSD detection (deeplsd-facts.md 3.2 steps 1-6).
// Knows nothing of the network or of Vulkan: it works on fields from any source (the UNet, the
// pseudo ground truth, a rasterizer).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dlsd/detector/line_options.hpp"
#include "dlsd/image.hpp"
#include "dlsd/lsd/lsd.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::detector {

// One image's planes at the processing size, each made once (make_frame) and read by every CPU
// stage that needs it; no stage recomputes a plane it is handed (docs/detect.md "One frame").
struct Frame {
  ImageView<const std::uint8_t> gray;  // the processing-size image (kept alive by the caller)
  // AF oriented by the image gradient (fields::oriented_level_angle, unmasked, [0, 2 pi)): the
  // surrogate angle, the inlier filter and refinement read it.
  Image<float> oriented;
  // The surrogate gradient (facts 3.2 steps 1-3): magnitude max(r - DF, 0); angle = the oriented
  // field, kNotDef (-1024) where the magnitude is below grad_thresh and on row 0 / column 0.
  // LSD grows regions on it and, without grad_nfa, validates and rescores on it.
  Image<float> magnitude, angle;
  // With LineOptions::valley_pass(): the oriented field on the DF's valley floor outside the band
  // (valley_angle), kNotDef elsewhere; the second LSD pass grows regions on it. Else empty.
  Image<float> valley_angle;
  // With grad_nfa: the gradient of the image blurred by nfa_sigma (lsd::NfaGradient, which
  // keeps that blur), which validates detections and rescores moved segments.
  lsd::NfaGradient nfa;
  // With LineOptions::faint_second(): the same blur's gradient under the faint validation's
  // threshold (it shares nfa's image), the second validation of long segments. Else empty.
  lsd::NfaGradient nfa_faint;
  // The image blurred by the gradient fit's sigma (gaussian_blur), which the fit reads
  // (fit_view). When that sigma is nfa_sigma the fit reads the very blur nfa keeps, and this
  // stays empty. Empty without the fit.
  Image<float> fit_image;
  bool fit_reads_nfa_image = false;
  ImageView<const float> fit_view() const { return fit_reads_nfa_image ? nfa.image() : fit_image.view(); }
};

// Builds the frame: the 7x7 orientation of the AF, the surrogate gradient and, with grad_nfa,
// the validation blur and its gradient angles; `fit_sigma` >= 0 also keeps the image blurred by
// it (one blur when it equals nfa_sigma). Each plane is reported to `log` when made.
Frame make_frame(ImageView<const std::uint8_t> gray, ImageView<const float> df, ImageView<const float> af,
                 const LineOptions& opt, double fit_sigma = -1, const PlaneLog& log = {});

struct FieldLines {
  Segments lines;                          // pixel centres at integer coordinates (docs/detect.md)
  std::vector<double> nfa;                 // -log10(NFA) from LSD (the score)
  std::vector<double> widths, precisions;  // LSD's rectangle of each line (width px, p), for rescore
  std::vector<double> inlier_fraction;     // of the DF/AF filter (1 when the filter is off)
  // With defer_short_faint: 1 where a short segment passed the faint validation under
  // faint_min_score (lsd::Detection::deferred); the caller keeps it only if its final segment
  // passes (kept_after_rescore). Else empty.
  std::vector<char> deferred;
  int lsd_count = 0;                       // segments before filtering
  double ms_lsd = 0, ms_filter = 0;        // stage times
};

// The surrogate gradient from the DF and the unmasked oriented field (make_frame's planes).
struct SurrogateGradient {
  Image<float> magnitude;
  Image<float> angle;
};
SurrogateGradient surrogate_gradient(ImageView<const float> df, ImageView<const float> oriented,
                                     const LineOptions& opt);

// The DF's valley floor outside the band (LineOptions::valley_max_df): `oriented` where the
// surrogate angle `band_angle` is kNotDef, DF < max_df and the DF is at most its bilinear values
// 1 px either side along the normal of `oriented` and below one of them; kNotDef elsewhere and on
// row 0 / column 0.
Image<float> valley_angle(ImageView<const float> df, ImageView<const float> oriented,
                          ImageView<const float> band_angle, double max_df);

// Fraction of the 50 samples of `s` that are DF/AF inliers (facts 3.2 step 5), given the
// oriented field O (no mask) in [0, 2 pi). With `nfa` (the frame's: the gradient of the image
// that validated the segment, kNotDef below LSD's threshold) a sample's angle test also
// passes where that gradient is defined and its level line lies within the angle tolerance of the
// segment (not in the reference; LineOptions::filter_image_angle), read on the windows of the
// NFA's grid when `nfa_offset` (LineOptions::nfa_offset) is not 0.
double inlier_fraction(const Segment& s, ImageView<const float> df, ImageView<const float> oriented,
                       Filtering mode, const lsd::NfaGradient* nfa = nullptr, double nfa_offset = 0);

// The score of segments moved after detection (fits, refinement): -log10(NFA) of each one's
// rectangle (the width and precision LSD gave line i of `fl`; segs[i] replaces fl.lines[i], in
// the fields' pixel coordinates), counted on the gradient that validated the detection (the
// frame's nfa with grad_nfa, else its surrogate): lsd::rescore. On fl.lines it returns
// fl.nfa, except for deferred lines, which are always counted again under the validation's rule.
std::vector<double> rescore(const Frame& frame, const FieldLines& fl, const Segments& segs,
                            const LineOptions& opt);
// Whether line i survives its final score (rescore's): every line but a deferred one whose
// final segment the validation's rule rejects (its score is then LSD's epsilon or under).
bool kept_after_rescore(const FieldLines& fl, std::size_t i, const std::vector<double>& score);

// LineOptions::faint_min_score `score` is a score at the input's resolution: the threshold
// for the fields of a w_in x h_in image processed at w x h. -log10(NFA) = evidence - log_tests,
// and the evidence of a clean edge grows with its length in pixels (k aligned pixels of n), so
// a segment of the processing size, 1 / s times as long in the input (s = the linear scale),
// would score (score_p + log_tests(w, h)) / s - log_tests(w_in, h_in) there: the threshold is
// s (score + log_tests(w_in, h_in)) - log_tests(w, h), but not under min(score, 10): faint
// texture scores 1-4 natively, and the formula's extrapolation would let it in on strong
// downscales (development benchmark through max_side 500: repeatability -0.003 to -0.006).
// A 64 px side of 10 grey levels scores 39 natively in 1600 x 1200 and 17-19 at 40 px through
// max_side 1000, where this gives 13.5 (30 natively). 0 (off) and a native size return `score`.
double faint_min_score_at(double score, int w_in, int h_in, int w, int h);

// Steps 4-5 on the frame: LSD in DeepLSD mode, inlier filter. With `defer_short_faint` (and
// LineOptions::faint_min_score in use) a short segment that the faint validation finds
// significant but under faint_min_score is kept as deferred (FieldLines::deferred): the fits
// and the end extension then move it, and the caller judges the final segment. A faint short
// edge's candidate from region growing is shorter than its edge (the 64 px side of a 10-level
// square: a candidate under faint_min_score, a final segment above it).
FieldLines lines_from_frame(const Frame& frame, ImageView<const float> df, const LineOptions& opt,
                            bool defer_short_faint = false);
// Steps 1-5: make_frame, then lines_from_frame.
FieldLines lines_from_fields(ImageView<const std::uint8_t> gray, ImageView<const float> df,
                             ImageView<const float> af, const LineOptions& opt);

}  // namespace dlsd::detector
