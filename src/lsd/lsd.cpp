// Public entry points: validation, conversion of the inputs into the reusable workspace, and
// the run-time choice between the two builds of the implementation (internal.hpp).
#include "dlsd/lsd/lsd.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string>

#include "dlsd/error.hpp"
#include "workspace.hpp"

namespace dlsd::lsd {

namespace detail {
// The two builds of core.cpp (same code; see internal.hpp).
namespace generic {
Result detect_classic(Workspace& ws, int w, int h, const Options& opt, const float* fin,
                      std::ptrdiff_t fstride);
Result detect_field(Workspace& ws, const FieldPlanes& p, const Options& opt);
std::vector<double> rescore_field(Workspace& ws, const FieldPlanes& p, const Options& opt,
                                  const std::vector<Detection>& d);
void nfa_words(const float* img, int w, int h, const Options& opt, Buf<std::uint16_t>& words);
double nfa_angle_at(const float* img, const std::uint16_t* words, int w, bool pytlsd, std::size_t k);
}  // namespace generic
#if DLSD_LSD_HAVE_FMA
namespace fma {
Result detect_classic(Workspace& ws, int w, int h, const Options& opt, const float* fin,
                      std::ptrdiff_t fstride);
Result detect_field(Workspace& ws, const FieldPlanes& p, const Options& opt);
std::vector<double> rescore_field(Workspace& ws, const FieldPlanes& p, const Options& opt,
                                  const std::vector<Detection>& d);
void nfa_words(const float* img, int w, int h, const Options& opt, Buf<std::uint16_t>& words);
}  // namespace fma
#endif
}  // namespace detail

namespace {

// Decided once per process; immutable afterwards. DLSD_LSD_NO_FMA=1 forces the generic build.
bool use_fma() {
#if DLSD_LSD_HAVE_FMA
  static const bool v = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                        !(std::getenv("DLSD_LSD_NO_FMA") && std::getenv("DLSD_LSD_NO_FMA")[0] == '1');
  return v;
#else
  return false;
#endif
}

Result classic(Workspace& ws, int w, int h, const Options& opt, const float* fin = nullptr,
               std::ptrdiff_t fstride = 0) {
#if DLSD_LSD_HAVE_FMA
  if (use_fma()) return detail::fma::detect_classic(ws, w, h, opt, fin, fstride);
#endif
  return detail::generic::detect_classic(ws, w, h, opt, fin, fstride);
}

void nfa_words(const float* img, int w, int h, const Options& opt, detail::Buf<std::uint16_t>& words) {
#if DLSD_LSD_HAVE_FMA
  if (use_fma()) return detail::fma::nfa_words(img, w, h, opt, words);
#endif
  detail::generic::nfa_words(img, w, h, opt, words);
}

void check(bool ok, const std::string& what) {
  if (!ok) fail(ErrorKind::Usage, "lsd: invalid option " + what);
}

template <class T>
void to_double(ImageView<const T> im, detail::Buf<double>& out, const char* what) {
  out.resize(std::size_t(im.width) * im.height);
  bool finite = true;
  for (int y = 0; y < im.height; ++y) {
    const T* r = im.row(y);
    double* o = out.data() + std::size_t(y) * im.width;
    for (int x = 0; x < im.width; ++x) {
      o[x] = double(r[x]);
      finite = finite && std::isfinite(o[x]);
    }
  }
  if (!finite) fail(ErrorKind::Input, std::string("lsd: ") + what + " contains NaN or infinity");
}

// Classic detection on a float image: with sub-sampling the Gaussian reads the floats directly
// (no double copy of the input; same result), after the same finiteness check.
Result classic_float(Workspace& ws, ImageView<const float> im, const Options& opt) {
  if (opt.scale == 1.0) {
    to_double(im, ws.img, "image");
    return classic(ws, im.width, im.height, opt);
  }
  // v - v is 0 for finite v and NaN otherwise; summed lane-wise (explicit vectors: a scalar
  // float sum would not vectorise) the lanes stay 0 exactly when all values are finite.
  typedef float V4f __attribute__((vector_size(16)));
  V4f acc = {0.f, 0.f, 0.f, 0.f};
  float tail = 0.f;
  for (int y = 0; y < im.height; ++y) {
    const float* r = im.row(y);
    int x = 0;
    for (; x + 4 <= im.width; x += 4) {
      V4f v;
      std::memcpy(&v, r + x, sizeof v);
      acc += v - v;
    }
    for (; x < im.width; ++x) tail += r[x] - r[x];
  }
  const bool finite = acc[0] == 0.f && acc[1] == 0.f && acc[2] == 0.f && acc[3] == 0.f && tail == 0.f;
  if (!finite) fail(ErrorKind::Input, "lsd: image contains NaN or infinity");
  return classic(ws, im.width, im.height, opt, im.data, im.stride);
}

std::string size_str(int w, int h) {
  return std::to_string(w) + "x" + std::to_string(h);
}

// The rows of a view as one contiguous block: its own memory, or (padded rows) a copy.
template <class T>
const T* contiguous(ImageView<const T> v, detail::Buf<T>& copy) {
  if (v.stride == v.width) return v.data;
  copy.resize(std::size_t(v.width) * v.height);
  for (int y = 0; y < v.height; ++y) std::copy_n(v.row(y), v.width, copy.data() + std::size_t(y) * v.width);
  return copy.data();
}

template <class T>
void check_finite(ImageView<const T> im, const char* what) {
  bool finite = true;
  for (int y = 0; y < im.height; ++y) {
    const T* r = im.row(y);
    for (int x = 0; x < im.width; ++x) finite = finite && std::isfinite(r[x]);
  }
  if (!finite) fail(ErrorKind::Input, std::string("lsd: ") + what + " contains NaN or infinity");
}

void check_same_size(int w, int h, int iw, int ih, const char* what) {
  if (iw != w || ih != h)
    fail(ErrorKind::Input, std::string("lsd: detect(image, field): grad_nfa needs ") + what +
                               " at the field's size (" + size_str(w, h) + "), got " + size_str(iw, ih));
}

// The least float f with double(f) >= v, and the greatest with double(f) <= v.
float float_at_least(double v) {
  const float f = float(v);
  return double(f) >= v ? f : std::nextafter(f, std::numeric_limits<float>::infinity());
}
float float_at_most(double v) {
  const float f = float(v);
  return double(f) <= v ? f : std::nextafter(f, -std::numeric_limits<float>::infinity());
}

// Checks the field (and the image or the given NFA angles with grad_nfa) and hands the planes
// to the implementation where they lie: no double copy of any plane. The NFA angles are made
// from the image only when they were not given.
// Rescoring on given NFA angles reads no field: then the field may be empty.
detail::FieldPlanes load_field(Workspace& ws, ImageView<const float> image, const GradientField& gf,
                               const Options& opt, bool rescoring = false) {
  const bool given = opt.grad_nfa && gf.nfa && !gf.nfa->empty();
  const bool second = opt.grad_nfa && gf.second && !gf.second->empty();
  if (second && !given)
    fail(ErrorKind::Usage, "lsd: a second validation needs the first's NFA gradient given");
  if (second && (gf.second->width() != gf.nfa->width() || gf.second->height() != gf.nfa->height()))
    fail(ErrorKind::Input, "lsd: the second NFA gradient's size differs from the first's");
  if (second && !(gf.second_min_length >= 0)) fail(ErrorKind::Usage, "lsd: second_min_length must be >= 0");
  if (second && !(gf.second_short_log_nfa >= 0))
    fail(ErrorKind::Usage, "lsd: second_short_log_nfa must be >= 0 (infinity: never)");
  auto given_planes = [&](detail::FieldPlanes& p) {
    p.nfa_offset = gf.nfa_offset;
    p.nfa_img = gf.nfa->image().data;  // an Image's own rows: contiguous
    p.nfa_words = gf.nfa->words();
    p.nfa_pytlsd = gf.nfa->pytlsd_window();
    if (!second) return;
    p.nfa2_img = gf.second->image().data;
    p.nfa2_words = gf.second->words();
    p.nfa2_pytlsd = gf.second->pytlsd_window();
    p.nfa2_offset = gf.second_offset;
    p.second_min_length = gf.second_min_length;
    p.second_short_log_nfa = gf.second_short_log_nfa;
    p.defer_short = gf.defer_short;
  };
  if (rescoring && given && gf.magnitude.empty() && gf.angle.empty()) {
    detail::FieldPlanes p;
    p.w = gf.nfa->width(), p.h = gf.nfa->height();
    given_planes(p);
    return p;
  }
  const int w = gf.magnitude.width, h = gf.magnitude.height;
  if (gf.magnitude.empty() || gf.angle.empty())
    fail(ErrorKind::Input, "lsd: detect(image, field): empty gradient field");
  if (gf.angle.width != w || gf.angle.height != h)
    fail(ErrorKind::Input, "lsd: detect(image, field): magnitude is " + size_str(w, h) + " but angle is " +
                               size_str(gf.angle.width, gf.angle.height));
  if (given) check_same_size(w, h, gf.nfa->width(), gf.nfa->height(), "the NFA gradient");
  if (opt.grad_nfa && !given) check_same_size(w, h, image.width, image.height, "the image");
  // One pass over both planes: finite values, no negative magnitude, and whether region growing
  // may use the unit vectors of the angles (region.cpp): its test equals the published one only
  // for angles in [-pi, 2pi] (the wrap of isaligned); any other value selects the exact path.
  // Four pixels at a time without branches: v - v is 0 for finite v and NaN otherwise, so the
  // sums stay 0 exactly when every value is finite; the other tests are OR-ed lane masks. The
  // angle range [-pi, 2pi] is the double one (region.cpp) tested on the floats: float to
  // double is exact and monotonic, so double(f) >= lo exactly when f >= the least float whose
  // double is >= lo (and likewise for hi), and kNotDef (-1024) is a float.
  typedef float F4 __attribute__((vector_size(16)));
  typedef int I4 __attribute__((vector_size(16)));
  static const float lo = float_at_least(-3.14159265358979323846),
                     hi = float_at_most(2 * 3.14159265358979323846);
  const float not_def = float(kNotDef);
  bool mag_finite = true, ang_finite = true, negative = false, units = true;
  auto outside = [&](float f) { return !(f == not_def || (f >= lo && f <= hi)); };
  for (int y = 0; y < h; ++y) {
    const float *m = gf.magnitude.row(y), *a = gf.angle.row(y);
    F4 fm{}, fa{};
    I4 neg{}, out{};
    int x = 0;
    for (; x + 4 <= w; x += 4) {
      F4 mv, av;
      std::memcpy(&mv, m + x, sizeof mv);
      std::memcpy(&av, a + x, sizeof av);
      fm += mv - mv, fa += av - av;
      neg |= mv < 0.0f;
      out |= !(av == not_def || (av >= lo && av <= hi));
    }
    for (int j = 0; j < 4; ++j) {
      mag_finite = mag_finite && fm[j] == 0.0f;
      ang_finite = ang_finite && fa[j] == 0.0f;
      negative = negative || neg[j] != 0;
      units = units && out[j] == 0;
    }
    for (; x < w; ++x) {
      mag_finite = mag_finite && std::isfinite(m[x]);
      ang_finite = ang_finite && std::isfinite(a[x]);
      negative = negative || m[x] < 0;
      units = units && !outside(a[x]);
    }
  }
  if (!mag_finite) fail(ErrorKind::Input, "lsd: gradient magnitude contains NaN or infinity");
  if (!ang_finite) fail(ErrorKind::Input, "lsd: gradient angle contains NaN or infinity");
  if (negative) fail(ErrorKind::Input, "lsd: gradient magnitude has a negative value");
  detail::FieldPlanes p;
  p.w = w, p.h = h;
  p.units = units;
  p.mag = contiguous(gf.magnitude, ws.fmag);
  p.ang = contiguous(gf.angle, ws.fang);
  if (given) {
    given_planes(p);
  } else if (opt.grad_nfa) {
    check_finite(image, "image");
    p.nfa_img = contiguous(image, ws.fimg);
    nfa_words(p.nfa_img, w, h, opt, ws.nwords);
    p.nfa_words = ws.nwords.data();
    p.nfa_pytlsd = opt.variant == Variant::Pytlsd;
    p.nfa_offset = gf.nfa_offset;
  }
  return p;
}

Result detect_on_field(Workspace& ws, ImageView<const float> image, const GradientField& gf,
                       const Options& opt) {
  const detail::FieldPlanes p = load_field(ws, image, gf, opt);
#if DLSD_LSD_HAVE_FMA
  if (use_fma()) return detail::fma::detect_field(ws, p, opt);
#endif
  return detail::generic::detect_field(ws, p, opt);
}

Workspace& local_workspace() {
  thread_local Workspace ws;
  return ws;
}

}  // namespace

const char* arch() {
  return use_fma() ? "fma" : "generic";
}

void validate(const Options& o) {
  check(std::isfinite(o.scale) && o.scale > 0 && o.scale <= 16,
        "scale = " + std::to_string(o.scale) + " (need 0 < scale <= 16)");
  check(std::isfinite(o.sigma_scale) && o.sigma_scale > 0,
        "sigma_scale = " + std::to_string(o.sigma_scale) + " (need > 0)");
  check(std::isfinite(o.quant) && o.quant >= 0, "quant = " + std::to_string(o.quant) + " (need >= 0)");
  check(std::isfinite(o.ang_th) && o.ang_th > 0 && o.ang_th < 180,
        "ang_th = " + std::to_string(o.ang_th) + " (need 0 < ang_th < 180)");
  check(std::isfinite(o.log_eps), "log_eps = " + std::to_string(o.log_eps) + " (need finite)");
  check(std::isfinite(o.density_th) && o.density_th >= 0 && o.density_th <= 1,
        "density_th = " + std::to_string(o.density_th) + " (need 0 <= density_th <= 1)");
  check(o.n_bins >= 1 && o.n_bins <= 65534, "n_bins = " + std::to_string(o.n_bins) + " (need 1..65534)");
  check(o.threads >= 0 && o.threads <= 1024, "threads = " + std::to_string(o.threads) + " (need 0..1024)");
}

double log_tests(int w, int h) {
  return 5.0 * (std::log10(double(w)) + std::log10(double(h))) / 2.0 + std::log10(11.0);
}

Options pytlsd_options(bool grad_nfa) {
  Options o;
  o.variant = Variant::Pytlsd;
  o.density_th = 0.0;
  o.grad_nfa = grad_nfa;
  return o;
}

Detector::Detector(const Options& opt) : opt_(opt), ws_(std::make_unique<Workspace>()) {
  validate(opt_);
}
Detector::~Detector() = default;
Detector::Detector(Detector&&) noexcept = default;
Detector& Detector::operator=(Detector&&) noexcept = default;

Result Detector::detect(ImageView<const float> image) {
  return classic_float(*ws_, image, opt_);
}

Result Detector::detect(ImageView<const float> image, const GradientField& gf) {
  return detect_on_field(*ws_, image, gf, opt_);
}

Result detect(ImageView<const float> image, const Options& opt) {
  validate(opt);
  return classic_float(local_workspace(), image, opt);
}

Result detect(ImageView<const std::uint8_t> image, const Options& opt) {
  validate(opt);
  Workspace& ws = local_workspace();
  to_double(image, ws.img, "image");
  return classic(ws, image.width, image.height, opt);
}

Result detect(ImageView<const float> image, const GradientField& gf, const Options& opt) {
  validate(opt);
  return detect_on_field(local_workspace(), image, gf, opt);
}

std::vector<double> rescore(ImageView<const float> image, const GradientField& gf,
                            const std::vector<Detection>& segments, const Options& opt) {
  validate(opt);
  Workspace& ws = local_workspace();
  const detail::FieldPlanes p = load_field(ws, image, gf, opt, /*rescoring=*/true);
#if DLSD_LSD_HAVE_FMA
  if (use_fma()) return detail::fma::rescore_field(ws, p, opt, segments);
#endif
  return detail::generic::rescore_field(ws, p, opt, segments);
}

NfaGradient nfa_gradient(Image<float> image, const Options& opt) {
  validate(opt);
  if (image.empty()) fail(ErrorKind::Input, "lsd: nfa_gradient: empty image");
  check_finite(ImageView<const float>(image.view()), "image");
  NfaGradient base;  // the image alone; its words follow
  base.image_ = std::make_shared<const Image<float>>(std::move(image));
  return nfa_gradient(base, opt);
}

NfaGradient nfa_gradient(const NfaGradient& same_image, const Options& opt) {
  validate(opt);
  if (same_image.empty()) fail(ErrorKind::Input, "lsd: nfa_gradient: empty image");
  const Image<float>& image = *same_image.image_;
  detail::Buf<std::uint16_t>& words = local_workspace().nwords;
  nfa_words(image.data(), image.width(), image.height(), opt, words);
  NfaGradient g;
  g.words_.assign(words.begin(), words.end());
  g.image_ = same_image.image_;
  g.pytlsd_ = opt.variant == Variant::Pytlsd;
  return g;
}

double NfaGradient::angle(int x, int y) const {
  // The angle LSD reads (internal.hpp Field::angle_at). It has no products, so both builds
  // give the same value; the words came from the build this process uses.
  const std::size_t k = std::size_t(y) * std::size_t(image_->width()) + std::size_t(x);
  return detail::generic::nfa_angle_at(image_->data(), words_.data(), image_->width(), pytlsd_, k);
}

}  // namespace dlsd::lsd
