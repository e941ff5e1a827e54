// The options of the CPU half of detection (DF/AF -> segments), on their own so that the
// public facade (dlsd/detector/detector.hpp) carries them without the detection internals.
#pragma once

#include <cstddef>
#include <functional>
#include <string>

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

// Reports each full-size plane the CPU stages make for an image (its name and bytes), once,
// when it is made (detector::make_frame): the instrumentation seam of the benchmark and of the
// tests that check that each plane is made once.
using PlaneLog = std::function<void(const char* plane, std::size_t bytes)>;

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
  // With grad_nfa, a filter sample whose AF disagrees with the segment still counts as an angle
  // inlier when the validating image's own gradient there is significant and perpendicular to it
  // (docs/detect.md "Filter"). The DF test stays. The AF is the network's estimate of a direction
  // the image measures directly on such pixels; on long clean edges, and on horizontal ones where
  // the sigmoid AF must reach its ends (0 or pi), it is off by 20-40 deg and the reference filter
  // drops the strongest edges of the image (issue 23). false = the reference's filter.
  bool filter_image_angle = true;
  double r = 5.0;  // line neighbourhood: the DF saturation of the model (5 px)
  // Where the fields put a line minus where it is, in pixels of the fields: 0.5 for models
  // trained on pytlsd's lines (the official checkpoints, net::LineFrame), 0 for the pixel-centre
  // frame (the bundled model). The Detector sets it from the weights, as r.
  double frame_offset = 0;
  // Faint edges (docs/detect.md "Faint edges"), with grad_nfa. Off (the default): the
  // validation as in the reference, on the blur. On, two changes that let a 10-level step pass:
  // 1. LSD's gradient threshold rho = 5.2 scaled by the blur's gain on a step
  //    (gaussian_step_gain: 0.50 at 0.8 px; a blur over 1 px keeps the 1 px value), so that a
  //    step counts as the raw image's validation counts it;
  // 2. the NFA counts the image-gradient windows that lie in a segment's rectangle. pytlsd's
  //    backward 2x2 window measures pixel (x, y)'s gradient at (x - 0.5, y - 0.5) (pixel
  //    centres), where fields in pytlsd's frame (the reference's) put pixel (x, y); fields in the
  //    pixel-centre frame put a step's line between two pixels, where a 1 px rectangle reads the
  //    window beside the step. Rectangles move by 0.5 - frame_offset onto the windows.
  // It finds edges down to 10 grey levels, and more faint texture: on the development benchmark
  // 18 % more lines, better LE, lower repeatability, so it is not the default for every length.
  bool faint_edges = false;
  // Long faint edges by default: a segment whose rectangle is at least this long (px of the
  // fields) and which the validation rejects is validated again as faint_edges validates, and
  // kept if it passes there (lsd::GradientField::second). The lines faint_edges adds are mostly
  // short faint texture, which costs repeatability; the long ones cost almost none
  // (docs/detect.md "Faint edges"). 0 = off; with faint_edges every length is validated so.
  double faint_min_length = 100;
  // Shorter segments that the validation rejects get the same second chance, but are kept only
  // if their score there (-log10 NFA) is at least this: a stricter epsilon for the short ones,
  // whose faint matches are mostly barely significant texture, so that a short, clean, faint
  // edge (a 64 px side at 10 grey levels) still passes. The detector judges the final segment
  // (after the fits and the end extension, which lengthen such an edge's candidate), and the
  // score at the input's resolution: on a downscaled image the threshold of the processing size
  // is lower (detector::faint_min_score_at). 0 = off.
  double faint_min_score = 30;
  // Valley floors (docs/detect.md "Valley floors"), with grad_nfa: after LSD on the band, LSD
  // runs again on the pixels outside it (DF >= r - grad_thresh) whose DF is under this and a
  // minimum across the line (at most its two neighbours 1 px along the normal of the oriented
  // field, and under one of them), and its segments are added. The model leaves the DF of some
  // faint short edges blunt (the top side of a 62.5 px square of 10 levels: 1.44 px along its
  // floor), so the band holds no pixel of them; the floor does. The band's own segments do not
  // change (valley pixels never join their regions, which cost repeatability when they did).
  // 1.5 = the DF bound of the inlier filter (Filtering::Normal), which drops segments on a
  // higher floor; 0 = off, as any value <= r - grad_thresh.
  double valley_max_df = 1.5;
  // Throws dlsd::Error(Usage) for NaN or out-of-range values.
  void validate() const;
  // The move of a rectangle onto the faint validation's windows (point 2 above).
  double faint_offset() const { return grad_nfa ? 0.5 - frame_offset : 0.0; }
  // The move of a rectangle onto the NFA gradient's grid (lsd::GradientField::nfa_offset).
  double nfa_offset() const { return faint_edges ? faint_offset() : 0.0; }
  // Whether long segments get the faint validation as a second chance (faint_min_length).
  bool faint_second() const {
    return grad_nfa && !faint_edges && (faint_min_length > 0 || faint_min_score > 0);
  }
  // Whether LSD runs a second time, on the valley floor outside the band (valley_max_df).
  bool valley_pass() const { return grad_nfa && valley_max_df > r - grad_thresh; }
};

}  // namespace dlsd::detector
