#include "dlsd/detector/lines_from_fields.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>

#include "dlsd/error.hpp"
#include "dlsd/fields/orientation.hpp"
#include "dlsd/gaussian_blur.hpp"
#include "dlsd/lsd/lsd.hpp"

namespace dlsd::detector {
namespace {

constexpr double kPi = std::numbers::pi;

// Four lanes (GCC vector extensions) for surrogate_gradient. Inlined in this file only, so the
// ABI note of -Wpsabi does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"
typedef double V4 __attribute__((vector_size(32)));
typedef float F4 __attribute__((vector_size(16)));
typedef int I4 __attribute__((vector_size(16)));

void check_same_size(ImageView<const std::uint8_t> gray, ImageView<const float> df,
                     ImageView<const float> af) {
  if (gray.empty()) fail(ErrorKind::Input, "lines_from_fields: empty image");
  if (df.width != gray.width || df.height != gray.height || af.width != gray.width ||
      af.height != gray.height)
    fail(ErrorKind::Internal, "lines_from_fields: DF/AF size differs from the image size");
}

// Bilinear DF read with neighbours clipped to the image. The reference gives weight 0 to a
// sample exactly on the last row/column (facts 3.2 step 5 QUIRK); we read the border value.
double read_bilinear(ImageView<const float> img, double x, double y) {
  x = std::clamp(x, 0.0, double(img.width - 1));
  y = std::clamp(y, 0.0, double(img.height - 1));
  const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
  const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  const double fx = x - x0, fy = y - y0;
  return (1 - fy) * ((1 - fx) * img(x0, y0) + fx * img(x1, y0)) +
         fy * ((1 - fx) * img(x0, y1) + fx * img(x1, y1));
}

// Circular distance of two angles (any range), in [0, pi]. The reference's min(|d|, 2 pi - |d|)
// goes negative when |d| > 2 pi and then accepts the sample (facts 3.2 QUIRK); we wrap properly.
double angle_distance(double a, double b) {
  double d = std::fmod(std::fabs(a - b), 2 * kPi);
  return std::min(d, 2 * kPi - d);
}

// Whether the validating image itself shows an edge along direction `dir` at (x, y): LSD's 2 x 2
// gradient of the pixel there (the frame's nfa gradient: the four pixels whose centres surround the
// point, so a step between rows or columns lies inside the window) is above the validation
// threshold (LSD's rho = q / sin(22.5 deg), IPOL 2012 section 3.2; with faint_edges scaled by the
// blur's step gain, nfa_gradient_options; kNotDef below it) and its level line is within `tol`
// of `dir` (mod pi): the alignment test of LSD's NFA, on the image that validated the segment.
bool image_confirms_direction(const lsd::NfaGradient& nfa, double offset, double x, double y, double dir,
                              double tol) {
  // With an offset (faint_edges), the window centred nearest the point on the NFA's grid
  // (LineOptions::nfa_offset); without, pixel floor(x, y) as before.
  const double g = offset != 0 ? offset + 0.5 : 0.0;
  const int x0 = std::clamp(int(std::floor(x + g)), 0, nfa.width() - 1),
            y0 = std::clamp(int(std::floor(y + g)), 0, nfa.height() - 1);
  const double a = nfa.angle(x0, y0);
  if (a == double(lsd::kNotDef)) return false;
  const double e = std::fmod(std::fabs(a - dir), kPi);
  return std::min(e, kPi - e) < tol;
}

// LSD in DeepLSD mode (facts 3.2 step 4): pytlsd's variant on the fields at scale 1.
lsd::Options field_lsd_options(const LineOptions& opt) {
  lsd::Options lo;
  lo.variant = lsd::Variant::Pytlsd;
  lo.scale = 1.0;
  lo.grad_nfa = opt.grad_nfa;
  return lo;
}

// The options of the frame's NFA gradient (lsd::nfa_gradient): LSD in DeepLSD mode, with
// faint_edges its threshold scaled by the blur's step gain.
lsd::Options nfa_gradient_options(const LineOptions& opt, bool faint) {
  lsd::Options o = field_lsd_options(opt);
  // LSD's threshold rho = q / sin(22.5 deg) bounds the raw 2x2 gradient's quantization error.
  // The blur scales a step's gradient by gaussian_step_gain (0.50 at 0.8 px): with faint_edges
  // (LineOptions) rho scales with it, so a step the raw image's validation counts (10 levels:
  // 10 > 5.2) is counted on the blur too (5.0 > 2.6); at nfa_sigma 0 the gain is 1. A blur wider than 1 px
  // keeps the 1 px value (0.38): its gradients are correlated over more than a pixel, against
  // the NFA's independent pixels, and a lower rho lets correlated noise through (test
  // BlurredNfaImageStillRejectsPureNoise at 2 px).
  if (faint) o.quant *= gaussian_step_gain(std::min(opt.nfa_sigma, 1.0));
  return o;
}

// The frame's gradients as lsd reads them: the validation (frame.nfa) and, with
// faint_second(), the faint one for long segments it rejects, on the windows (faint_edges' move).
lsd::GradientField gradient_field(const Frame& frame, const LineOptions& opt, bool defer_short = false) {
  lsd::GradientField gf{frame.magnitude.view(), frame.angle.view(), &frame.nfa, opt.nfa_offset()};
  if (!frame.nfa_faint.empty()) {
    gf.second = &frame.nfa_faint;
    gf.second_offset = opt.faint_offset();
    constexpr double kNever = std::numeric_limits<double>::infinity();
    gf.second_min_length = opt.faint_min_length > 0 ? opt.faint_min_length : kNever;
    gf.second_short_log_nfa = opt.faint_min_score > 0 ? opt.faint_min_score : kNever;
    gf.defer_short = defer_short && opt.faint_min_score > 0;
  }
  return gf;
}

}  // namespace

Filtering parse_filtering(const std::string& s) {
  if (s == "off" || s == "none") return Filtering::Off;
  if (s == "normal") return Filtering::Normal;
  if (s == "strict") return Filtering::Strict;
  fail(ErrorKind::Usage, "unknown filtering '" + s + "' (use off, normal or strict)");
}

const char* to_string(Filtering f) {
  switch (f) {
    case Filtering::Off:
      return "off";
    case Filtering::Normal:
      return "normal";
    case Filtering::Strict:
      return "strict";
  }
  return "?";
}

Rank parse_rank(const std::string& s) {
  if (s == "score") return Rank::Score;
  if (s == "length") return Rank::Length;
  fail(ErrorKind::Usage, "unknown rank '" + s + "' (use score or length)");
}

void LineOptions::validate() const {
  if (!std::isfinite(r) || r <= 0 || r > 100)
    fail(ErrorKind::Usage, "r must be in (0, 100], got " + std::to_string(r));
  if (!std::isfinite(nfa_sigma) || nfa_sigma < 0 || nfa_sigma > 10)
    fail(ErrorKind::Usage, "nfa_sigma must be in [0, 10] px, got " + std::to_string(nfa_sigma));
  if (!(faint_min_length >= 0) || !std::isfinite(faint_min_length))
    fail(ErrorKind::Usage, "faint_min_length must be >= 0 px, got " + std::to_string(faint_min_length));
  if (!(faint_min_score >= 0) || !std::isfinite(faint_min_score))
    fail(ErrorKind::Usage, "faint_min_score must be >= 0, got " + std::to_string(faint_min_score));
  if (!(valley_max_df >= 0) || valley_max_df > r)
    fail(ErrorKind::Usage, "valley_max_df must be in [0, r = " + std::to_string(r) + "] px, got " +
                               std::to_string(valley_max_df));
  if (!std::isfinite(grad_thresh) || grad_thresh <= 0 || grad_thresh >= r)
    fail(ErrorKind::Usage,
         "grad_thresh must be in (0, r = " + std::to_string(r) + "), got " + std::to_string(grad_thresh));
}

// Built for AVX2 and the baseline (target_clones; no FMA, so the same bits), four pixels at a time.
[[gnu::target_clones("avx2", "default")]] SurrogateGradient surrogate_gradient(
    ImageView<const float> df, ImageView<const float> oriented, const LineOptions& opt) {
  if (df.width != oriented.width || df.height != oriented.height)
    fail(ErrorKind::Internal, "surrogate_gradient: DF and oriented field sizes differ");
  SurrogateGradient g;
  g.magnitude = Image<float>(df.width, df.height);
  g.angle = Image<float>(df.width, df.height);
  const double r = opt.r, thresh = opt.grad_thresh;
  const float not_def = float(lsd::kNotDef);
  for (int y = 0; y < df.height; ++y) {
    const float *d = df.row(y), *o = oriented.row(y);
    float *mag = &g.magnitude(0, y), *ang = &g.angle(0, y);
    // Step 3, and the reference's mask of row 0 / column 0 (where its image gradient is partial).
    const bool masked_row = y == 0;
    auto pixel = [&](int x) {
      const double m = std::max(r - double(d[x]), 0.0);  // facts 3.2 step 1
      mag[x] = float(m);
      ang[x] = m < thresh || masked_row ? not_def : o[x];
    };
    int x = 0;
    for (; x + 4 <= df.width; x += 4) {  // pixel() on four lanes: the same operations
      F4 dv, ov;
      std::memcpy(&dv, d + x, sizeof dv);
      std::memcpy(&ov, o + x, sizeof ov);
      V4 m = r - __builtin_convertvector(dv, V4);
      m = m < 0.0 ? V4{} : m;  // std::max(m, 0.0), NaN kept
      const F4 mf = __builtin_convertvector(m, F4);
      const I4 undef = __builtin_convertvector(m < thresh, I4) | (I4{} - int(masked_row));
      const F4 av = undef ? F4{} + not_def : ov;
      std::memcpy(mag + x, &mf, sizeof mf);
      std::memcpy(ang + x, &av, sizeof av);
    }
    for (; x < df.width; ++x) pixel(x);
    ang[0] = not_def;
  }
  return g;
}

Image<float> valley_angle(ImageView<const float> df, ImageView<const float> oriented,
                          ImageView<const float> band_angle, double max_df) {
  const float not_def = float(lsd::kNotDef);
  Image<float> out(df.width, df.height, not_def);
  for (int y = 1; y < df.height; ++y) {  // row 0 and column 0 stay masked, as in the band
    const float *d = df.row(y), *o = oriented.row(y), *band = band_angle.row(y);
    float* v = &out(0, y);
    for (int x = 1; x < df.width; ++x) {
      if (band[x] != not_def || !(d[x] < max_df)) continue;
      // The oriented field is the level-line angle, along the line: its normal is (-sin, cos).
      const double nx = -std::sin(double(o[x])), ny = std::cos(double(o[x]));
      const double a = read_bilinear(df, x + nx, y + ny), b = read_bilinear(df, x - nx, y - ny);
      // A floor, not a plateau: a line between two pixel rows ties them, so one side may be equal.
      if (d[x] <= a && d[x] <= b && d[x] < std::max(a, b)) v[x] = o[x];
    }
  }
  return out;
}

double inlier_fraction(const Segment& s, ImageView<const float> df, ImageView<const float> oriented,
                       Filtering mode, const lsd::NfaGradient* nfa, double nfa_offset) {
  if (mode == Filtering::Off) return 1.0;
  const double df_th = mode == Filtering::Strict ? 1.0 : 1.5;
  const double ang_th = mode == Filtering::Strict ? kPi / 12 : kPi / 9;
  const double ori = fields::line_orientation(s, oriented);
  const double dir = std::atan2(s.y2 - s.y1, s.x2 - s.x1);
  constexpr int kSamples = 50;
  int inliers = 0;
  for (int i = 0; i < kSamples; ++i) {
    const double t = double(i) / (kSamples - 1);
    const double x = s.x1 + t * (s.x2 - s.x1), y = s.y1 + t * (s.y2 - s.y1);
    const bool ok_df = read_bilinear(df, x, y) < df_th;
    const bool ok_ang =
        angle_distance(fields::read_nearest(oriented, x, y), ori) < ang_th ||
        (nfa && !nfa->empty() && image_confirms_direction(*nfa, nfa_offset, x, y, dir, ang_th));
    inliers += ok_df && ok_ang;
  }
  return double(inliers) / kSamples;
}

Frame make_frame(ImageView<const std::uint8_t> gray, ImageView<const float> df, ImageView<const float> af,
                 const LineOptions& opt, double fit_sigma, const PlaneLog& log) {
  opt.validate();
  check_same_size(gray, df, af);
  auto made = [&](const char* name, const auto& plane) {
    if (log) log(name, plane.size() * sizeof(*plane.data()));
  };
  Frame f;
  f.gray = gray;
  f.oriented = fields::oriented_level_angle(af, gray, /*mask=*/false);
  made("oriented", f.oriented);
  SurrogateGradient g = surrogate_gradient(df, f.oriented.view(), opt);
  f.magnitude = std::move(g.magnitude);
  f.angle = std::move(g.angle);
  made("magnitude", f.magnitude);
  made("angle", f.angle);
  if (opt.valley_pass()) {
    f.valley_angle = valley_angle(df, f.oriented.view(), f.angle.view(), opt.valley_max_df);
    made("valley_angle", f.valley_angle);
  }
  const bool fit = fit_sigma >= 0;
  if (opt.grad_nfa) {
    // The image whose gradient the NFA counts. The reference uses the raw image at scale 1,
    // where pixel noise scatters the 2x2 gradient angles and rejects faint true lines; a blur of
    // nfa_sigma restores the smoothing LSD applies before its own gradient (facts 4.2 step 1).
    // Only the validation sees it: region growing and rectangles come from the fields.
    Image<float> blurred = gaussian_blur(gray, opt.nfa_sigma);
    made("blur", blurred);
    f.nfa = lsd::nfa_gradient(std::move(blurred), nfa_gradient_options(opt, opt.faint_edges));
    if (log) log("nfa_words", std::size_t(gray.width) * std::size_t(gray.height) * sizeof(std::uint16_t));
    if (opt.faint_second()) {
      f.nfa_faint = lsd::nfa_gradient(f.nfa, nfa_gradient_options(opt, true));
      if (log)
        log("nfa_faint_words", std::size_t(gray.width) * std::size_t(gray.height) * sizeof(std::uint16_t));
    }
    f.fit_reads_nfa_image = fit && fit_sigma == opt.nfa_sigma;
  }
  if (fit && !f.fit_reads_nfa_image) {
    f.fit_image = gaussian_blur(gray, fit_sigma);
    made("fit_blur", f.fit_image);
  }
  return f;
}

FieldLines lines_from_frame(const Frame& frame, ImageView<const float> df, const LineOptions& opt,
                            bool defer_short_faint) {
  opt.validate();
  using Clock = std::chrono::steady_clock;
  auto ms = [](Clock::time_point t0) {
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  };
  auto t0 = Clock::now();
  FieldLines out;
  lsd::GradientField gf = gradient_field(frame, opt, defer_short_faint);
  lsd::Result res = lsd::detect({}, gf, field_lsd_options(opt));
  if (!frame.valley_angle.empty()) {  // the second pass (LineOptions::valley_max_df)
    gf.angle = frame.valley_angle.view();
    lsd::Result floor = lsd::detect({}, gf, field_lsd_options(opt));
    res.lines.insert(res.lines.end(), floor.lines.begin(), floor.lines.end());
  }
  out.ms_lsd = ms(t0);
  t0 = Clock::now();
  out.lsd_count = int(res.lines.size());
  // With grad_nfa the image validated the segments, so its own gradient may confirm their
  // direction where the AF disagrees (LineOptions::filter_image_angle).
  // A segment the faint validation accepted is confirmed on its gradient, at its windows.
  const bool confirm = opt.grad_nfa && opt.filter_image_angle;
  for (const auto& d : res.lines) {
    const double f = inlier_fraction(d.seg, df, frame.oriented.view(), opt.filtering,
                                     confirm ? (d.second ? &frame.nfa_faint : &frame.nfa) : nullptr,
                                     d.second ? opt.faint_offset() : opt.nfa_offset());
    if (opt.filtering != Filtering::Off && !(f > 0.5)) continue;  // strictly more than half
    out.lines.push_back(d.seg);
    out.nfa.push_back(d.log_nfa);
    out.widths.push_back(d.width);
    out.precisions.push_back(d.p);
    out.inlier_fraction.push_back(f);
    if (defer_short_faint) out.deferred.push_back(d.deferred ? 1 : 0);
  }
  out.ms_filter = ms(t0);
  return out;
}

FieldLines lines_from_fields(ImageView<const std::uint8_t> gray, ImageView<const float> df,
                             ImageView<const float> af, const LineOptions& opt) {
  return lines_from_frame(make_frame(gray, df, af, opt), df, opt);
}

std::vector<double> rescore(const Frame& frame, const FieldLines& fl, const Segments& segs,
                            const LineOptions& opt) {
  if (segs.size() != fl.lines.size()) fail(ErrorKind::Internal, "rescore: one segment per detected line");
  // A segment that did not move keeps LSD's value (the rectangle rebuilt from its endpoints can
  // differ from LSD's by an ulp, which moves a pixel lying exactly on its border); a deferred
  // one is counted again under the rule, which LSD's value did not pass.
  std::vector<lsd::Detection> moved;
  std::vector<std::size_t> at;
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment &a = segs[i], &b = fl.lines[i];
    const bool deferred = !fl.deferred.empty() && fl.deferred[i];
    if (!deferred && a.x1 == b.x1 && a.y1 == b.y1 && a.x2 == b.x2 && a.y2 == b.y2) continue;
    moved.push_back({segs[i], fl.widths[i], fl.precisions[i], 0.0});
    at.push_back(i);
  }
  std::vector<double> out = fl.nfa;
  if (moved.empty()) return out;
  const std::vector<double> s = lsd::rescore({}, gradient_field(frame, opt), moved, field_lsd_options(opt));
  for (std::size_t k = 0; k < at.size(); ++k) out[at[k]] = s[k];
  return out;
}

double faint_min_score_at(double score, int w_in, int h_in, int w, int h) {
  if (!(score > 0) || (w == w_in && h == h_in)) return score;
  const double s = std::sqrt(double(w) * h / (double(w_in) * h_in));
  const double t = s * (score + lsd::log_tests(w_in, h_in)) - lsd::log_tests(w, h);
  // Faint texture scores 1-4 natively (docs/detect.md): the floor keeps it out where the
  // formula would not (a downscale by 3 would ask for epsilon's; development benchmark through
  // max_side 500: repeatability -0.003 to -0.006 without the floor, -0.002 to +0.002 with it).
  constexpr double kTextureFloor = 10;
  return std::max(t, std::min(score, kTextureFloor));
}

bool kept_after_rescore(const FieldLines& fl, std::size_t i, const std::vector<double>& score) {
  // rescore's value passes the rule exactly when it exceeds LSD's epsilon (the log_eps of
  // field_lsd_options, the default).
  return fl.deferred.empty() || !fl.deferred[i] || score[i] > lsd::Options{}.log_eps;
}

}  // namespace dlsd::detector
