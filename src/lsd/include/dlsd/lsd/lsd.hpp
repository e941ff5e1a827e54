// Line Segment Detector (von Gioi, Jakubowicz, Morel, Randall: PAMI 2010; IPOL 2012), written
// from the published algorithm, plus the extension DeepLSD needs: detection on an external
// gradient magnitude/angle field (the variant of pytlsd, see docs/deeplsd-facts.md section 4).
//
// Thread safety: the free detect() functions keep no state between calls (each thread reuses
// its own thread_local buffers); any number of threads may call them at once. A Detector object
// owns its buffers and must be used by one thread at a time.
//
// CONTRACT (other modules code against these declarations; extend, do not break).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"

namespace dlsd::lsd {

// Marks an undefined gradient angle in an external angle field (pytlsd's NOTDEF).
inline constexpr float kNotDef = -1024.0f;

enum class Variant {
  Ipol16,  // LSD 1.6 as published: forward 2x2 gradient, density refinement, +0.5 output offset
  Pytlsd,  // pytlsd's variant used by DeepLSD: backward gradient, no refine, no +0.5 (facts 4.4)
};

// Frame of the returned endpoints (docs/lsd.md "Pixel conventions"). PixelCenter, the default
// of every variant, is exact at every scale: a step between columns 99 and 100 lies at 99.5.
enum class Coords {
  PixelCenter,  // integer coordinates are pixel centres; the top-left pixel's centre is (0, 0)
  PixelCorner,  // integer coordinates are pixel top-left corners (PixelCenter + 0.5)
  Pytlsd,       // what pytlsd prints: raw / scale, i.e. PixelCenter + 0.5 / scale on an image
                //   (+0.625 px at scale 0.8); on an external field the field's own coordinates
  Lsd16,        // what LSD 1.6 prints: its origin is the centre of pixel (0, 0), so PixelCenter
  Native,       // the variant's reference program: Ipol16 -> Lsd16, Pytlsd -> Pytlsd
};

struct Options {
  Variant variant = Variant::Ipol16;
  double scale = 0.8;        // Gaussian sub-sampling factor (1 = none)
  double sigma_scale = 0.6;  // sigma = sigma_scale / scale when scale < 1
  double quant = 2.0;        // bound on gradient quantization error -> gradient threshold
  double ang_th = 22.5;      // angle tolerance in degrees
  double log_eps = 0.0;      // detection threshold: -log10(NFA) > log_eps
  double density_th = 0.7;   // minimal density of aligned points in the rectangle (Ipol16 only)
  int n_bins = 1024;         // bins of the gradient pseudo-ordering
  bool grad_nfa = false;     // external-gradient mode: validate NFA with the real image gradient
  Coords coords = Coords::PixelCenter;
  int threads = 1;  // >1: the per-pixel stages (sub-sampling, gradient) run in bands
};

// pytlsd's settings as DeepLSD uses them (facts 3.2 step 4, 4.1): Variant::Pytlsd, density 0.
// For detect(image, field, opt) the scale is irrelevant (fields are used at scale 1). The frame
// stays PixelCenter: set coords = Coords::Pytlsd for pytlsd's own numbers.
Options pytlsd_options(bool grad_nfa = false);

struct Detection {
  Segment seg;         // endpoints (x, y); convention given by Options::coords
  double width = 0;    // rectangle width in pixels (of the input image)
  double p = 0;        // angle precision (fraction of pi)
  double log_nfa = 0;  // -log10(NFA)
  bool second = false;  // validated by GradientField::second (the first validation rejected it)
  // Kept by GradientField::defer_short: shorter than second_min_length, significant on `second`
  // but under second_short_log_nfa there. The caller judges the final segment (rescore's rule).
  bool deferred = false;
};

struct Result {
  std::vector<Detection> lines;
};

// External gradient field at the image's resolution. angle = level-line angle in radians in
// pytlsd's convention (gradient angle - pi/2), kNotDef where undefined. The planes are read
// where they lie (no copy; a view with padded rows is copied once).
class NfaGradient;
struct GradientField {
  ImageView<const float> magnitude;
  ImageView<const float> angle;
  // Optional, for opt.grad_nfa: the image gradient that the NFA counts alignment in, as
  // nfa_gradient(image, opt) made it. Given, detect and rescore use it and ignore the image
  // (which may then be empty); otherwise each call computes it from the image.
  const NfaGradient* nfa = nullptr;
  // With opt.grad_nfa: where the NFA gradient's pixels lie relative to the field's. The NFA
  // counts a rectangle of the field on the gradient's pixels inside the rectangle moved by
  // (nfa_offset, nfa_offset). 0 (the reference) counts the field's own pixels.
  double nfa_offset = 0;
  // Optional, with opt.grad_nfa and `nfa` given: a second validation. A candidate whose
  // rectangle is at least second_min_length px long and which the NFA on `nfa` rejects is
  // validated on `second` (counted at second_offset, as nfa_offset for `nfa`) and kept, with
  // that NFA and Detection::second set, if it passes there. A shorter one is validated there
  // too when second_short_log_nfa is finite, and kept only if its -log10(NFA) there is at least
  // that (a stricter epsilon, 10^-second_short_log_nfa). rescore applies the same rule.
  const NfaGradient* second = nullptr;
  double second_offset = 0;
  double second_min_length = 0;
  double second_short_log_nfa = std::numeric_limits<double>::infinity();
  // detect only: a shorter candidate that passes `second` at epsilon but scores under
  // second_short_log_nfa is kept too, with Detection::deferred set, for the caller to judge
  // after it has moved the segment (the fits and the end extension lengthen a faint short
  // edge's candidate; rescore of the final segment applies the rule).
  bool defer_short = false;
};

// The real image's gradient that validates detections on an external field with grad_nfa
// (facts 4.3): the variant's 2x2 window on the image at scale 1, level-line angles in doubles
// (as the published program keeps them: rounded to float they would move alignment tests),
// kNotDef where |g| <= quant / sin(ang_th) and on the rows / columns without a window. Made once
// per image (nfa_gradient), it serves detect, rescore (GradientField::nfa) and the caller
// (angle). It keeps the image and one 16-bit word per pixel: NOTDEF, or the angle to 1e-6 rad.
// The exact angle is computed where it is read, and LSD decides almost every alignment test on
// the word (docs/lsd.md "Exactness"), so most of the atan2 of a full plane are never evaluated.
class NfaGradient {
 public:
  NfaGradient() = default;
  bool empty() const { return !image_ || image_->empty(); }
  int width() const { return image_ ? image_->width() : 0; }
  int height() const { return image_ ? image_->height() : 0; }
  ImageView<const float> image() const { return image_ ? image_->view() : ImageView<const float>{}; }
  // The angle at pixel (x, y) (inside the image), or kNotDef: the value a stored plane of
  // angles would hold there.
  double angle(int x, int y) const;
  // The implementation's per-pixel words (src/lsd/internal.hpp), row-major.
  const std::uint16_t* words() const { return words_.data(); }
  bool pytlsd_window() const { return pytlsd_; }

 private:
  friend NfaGradient nfa_gradient(Image<float> image, const Options& opt);
  friend NfaGradient nfa_gradient(const NfaGradient& same_image, const Options& opt);
  std::shared_ptr<const Image<float>> image_;  // shared by the gradients of one image
  std::vector<std::uint16_t> words_;
  bool pytlsd_ = true;
};
// Takes the image (e.g. the blur the caller made for it) and returns its gradient; Input error
// for an empty image or one with NaN or infinity.
NfaGradient nfa_gradient(Image<float> image, const Options& opt);
// The gradient of the image another NfaGradient keeps, under other options (e.g. another
// threshold quant): the image is shared, not copied; only the words are new.
NfaGradient nfa_gradient(const NfaGradient& same_image, const Options& opt);

// Classic detection on a gray image (values 0..255 as in the references).
Result detect(ImageView<const float> image, const Options& opt = {});
Result detect(ImageView<const std::uint8_t> image, const Options& opt = {});
// Exact-match forwarders for mutable views (ImageView's converting constructor is unconstrained,
// so a mutable view would otherwise match both overloads above).
inline Result detect(ImageView<float> image, const Options& opt = {}) {
  return detect(ImageView<const float>(image), opt);
}
inline Result detect(ImageView<std::uint8_t> image, const Options& opt = {}) {
  return detect(ImageView<const std::uint8_t>(image), opt);
}

// DeepLSD mode: region growing on `field`; `image` is only read when opt.grad_nfa is true
// (it may be empty otherwise). The field must have the image's size and is used at scale 1
// (opt.scale is ignored).
Result detect(ImageView<const float> image, const GradientField& field, const Options& opt);

struct Workspace;  // reusable buffers (internal)

// Caller-owned detector: keeps its buffers between calls (no page faults from fresh
// allocations). Not thread-safe: use one per thread.
class Detector {
 public:
  explicit Detector(const Options& opt = {});
  ~Detector();
  Detector(Detector&&) noexcept;
  Detector& operator=(Detector&&) noexcept;
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  const Options& options() const { return opt_; }
  Result detect(ImageView<const float> image);
  Result detect(ImageView<const float> image, const GradientField& field);

 private:
  Options opt_;
  std::unique_ptr<Workspace> ws_;
};

// The score of given segments as detect(image, field, opt) scores its detections: -log10(NFA) of
// the rectangle (seg, width, precision p of each Detection; seg in the field's pixel
// coordinates, i.e. PixelCenter), alignment counted in the field, or with opt.grad_nfa in the
// image's gradient. On detect's own output it returns each log_nfa; on segments moved after
// detection (sub-pixel fits, refinement) it says how well the gradient supports them there.
// With opt.grad_nfa and field.nfa given, the field's magnitude and angle may be empty
// (they are not read).
std::vector<double> rescore(ImageView<const float> image, const GradientField& field,
                            const std::vector<Detection>& segments, const Options& opt);

// Throws dlsd::Error(Usage) naming the bad parameter (NaN, out of range).
void validate(const Options& opt);

// log10 of the number of tests of a w x h image, (w h)^(5/2) * 11 (IPOL 2012 section 2.6,
// with the 11 precision values of the rectangle improvement): what -log10(NFA) subtracts.
double log_tests(int w, int h);

// Which build of the implementation runs: "fma" (x86-64 with FMA: fused multiply-adds like the
// reference binaries, bit-identical to ../shared/data/lsd-reference in classic mode) or
// "generic" (strict IEEE). Set DLSD_LSD_NO_FMA=1 to force "generic". See docs/lsd.md.
const char* arch();

}  // namespace dlsd::lsd
