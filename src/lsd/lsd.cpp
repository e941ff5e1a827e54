// LSD driver (IPOL 2012, Algorithm 1 "LSD"): scale, gradient, pseudo-order, then for each seed
// grow a region, approximate it by a rectangle, optionally refine it (LSD 1.6 density test),
// improve and validate it by its NFA.
#include "dlsd/lsd/lsd.hpp"

#include <cmath>
#include <string>
#include <thread>

#include "dlsd/error.hpp"
#include "internal.hpp"

namespace dlsd::lsd {

struct Workspace {
  std::vector<double> img, aux, scaled;  // input as double, x-filtered, sub-sampled
  std::vector<double> ang, mag;          // field used for growing (and for NFA by default)
  std::vector<double> nang, nmag;        // real-image field for grad_nfa
  std::vector<std::uint16_t> bins;
  std::vector<std::uint32_t> counts, list;
  std::vector<std::uint8_t> used;
  std::vector<detail::Pt> reg;
};

namespace {

using detail::Field;
using detail::Rect;

void check(bool ok, const std::string& what) {
  if (!ok) fail(ErrorKind::Usage, "lsd: invalid option " + what);
}

int thread_count(const Options& o) {
  if (o.threads > 0) return o.threads;
  return int(std::max(1u, std::thread::hardware_concurrency()));
}

template <class T>
void to_double(ImageView<const T> im, std::vector<double>& out, const char* what) {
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

// Endpoints and width in the requested convention (docs/lsd.md "Pixel conventions").
Detection make_detection(const Rect& r, double log_nfa, const Options& opt, double scale) {
  // Offset that maps the raw gradient-grid coordinate to pixel-centre coordinates of the
  // sub-sampled image: the forward 2x2 window sits at +0.5, the backward one at -0.5.
  const double to_center = opt.variant == Variant::Ipol16 ? 0.5 : -0.5;
  double pre = to_center, post = 0.0;
  if (opt.coords == Coords::PixelCorner) post = 0.5;
  if (opt.coords == Coords::Native && opt.variant == Variant::Pytlsd) pre = 0.0;
  Detection d;
  d.seg = {(r.x1 + pre) / scale + post, (r.y1 + pre) / scale + post, (r.x2 + pre) / scale + post,
           (r.y2 + pre) / scale + post};
  d.width = r.width / scale;
  d.p = r.p;
  d.log_nfa = log_nfa;
  return d;
}

// Seeds in pseudo-order -> validated segments. `f` drives growing and rectangles, `nf` the NFA.
Result run(Workspace& ws, const Field& f, const Field& nf, const Options& opt, double scale) {
  const double prec = detail::kPi * opt.ang_th / 180.0;
  const double p = opt.ang_th / 180.0;
  const double logNT = 5.0 * (std::log10(double(f.w)) + std::log10(double(f.h))) / 2.0 + std::log10(11.0);
  const int min_reg_size = int(-logNT / std::log10(p));
  const bool do_refine = opt.variant == Variant::Ipol16 && opt.density_th > 0;
  detail::pseudo_order(f, opt.n_bins, ws.bins, ws.counts, ws.list);
  const std::size_t n = std::size_t(f.w) * f.h;
  ws.used.assign(n, detail::kNotUsed);
  if (ws.reg.size() < n) ws.reg.resize(n);
  Result res;
  Rect rec{};
  for (const std::uint32_t idx : ws.list) {
    if (ws.used[idx] != detail::kNotUsed) continue;
    const int x = int(idx % std::uint32_t(f.w)), y = int(idx / std::uint32_t(f.w));
    int reg_size = 0;
    double reg_angle = 0;
    detail::region_grow(x, y, f, ws.reg, reg_size, reg_angle, ws.used.data(), prec);
    if (reg_size < min_reg_size) continue;
    detail::region2rect(ws.reg.data(), reg_size, f, reg_angle, prec, p, rec);
    if (do_refine &&
        !detail::refine(ws.reg, reg_size, f, reg_angle, prec, p, rec, ws.used.data(), opt.density_th))
      continue;
    const double log_nfa = detail::rect_improve(rec, nf, logNT, opt.log_eps);
    if (log_nfa <= opt.log_eps) continue;
    res.lines.push_back(make_detection(rec, log_nfa, opt, scale));
  }
  return res;
}

double grad_threshold(const Options& opt) {
  return opt.quant / std::sin(detail::kPi * opt.ang_th / 180.0);
}

// ws.img holds the image as double: scale, gradient, detect.
Result detect_classic(Workspace& ws, int w, int h, const Options& opt) {
  if (w < 2 || h < 2) return {};
  const int thr = thread_count(opt);
  const double* src = ws.img.data();
  int sw = w, sh = h;
  if (opt.scale != 1.0) {
    detail::gaussian_sample(ws.img.data(), w, h, opt.scale, opt.sigma_scale, ws.aux, ws.scaled, sw, sh, thr);
    src = ws.scaled.data();
  }
  if (sw < 2 || sh < 2) return {};
  detail::gradient(src, sw, sh, opt.variant, grad_threshold(opt), ws.ang, ws.mag, thr);
  const Field f{sw, sh, ws.ang.data(), ws.mag.data()};
  return run(ws, f, f, opt, opt.scale);
}

Result detect_field(Workspace& ws, ImageView<const float> image, const GradientField& field,
                    const Options& opt) {
  const int w = field.magnitude.width, h = field.magnitude.height;
  if (field.magnitude.empty() || field.angle.empty())
    fail(ErrorKind::Input, "lsd: detect(image, field): empty gradient field");
  if (field.angle.width != w || field.angle.height != h)
    fail(ErrorKind::Input, "lsd: detect(image, field): magnitude is " + std::to_string(w) + "x" +
                               std::to_string(h) + " but angle is " + std::to_string(field.angle.width) +
                               "x" + std::to_string(field.angle.height));
  if (opt.grad_nfa && (image.width != w || image.height != h))
    fail(ErrorKind::Input, "lsd: detect(image, field): grad_nfa needs the image at the field's size (" +
                               std::to_string(w) + "x" + std::to_string(h) + "), got " +
                               std::to_string(image.width) + "x" + std::to_string(image.height));
  to_double(field.magnitude, ws.mag, "gradient magnitude");
  to_double(field.angle, ws.ang, "gradient angle");
  for (const double m : ws.mag)
    if (m < 0) fail(ErrorKind::Input, "lsd: gradient magnitude has a negative value");
  if (w < 2 || h < 2) return {};
  const Field f{w, h, ws.ang.data(), ws.mag.data()};
  if (!opt.grad_nfa) return run(ws, f, f, opt, 1.0);
  // grad_nfa: the NFA counts alignment in the real image's gradient at scale 1 (facts 4.3).
  to_double(image, ws.img, "image");
  detail::gradient(ws.img.data(), w, h, opt.variant, grad_threshold(opt), ws.nang, ws.nmag,
                   thread_count(opt));
  const Field nf{w, h, ws.nang.data(), ws.nmag.data()};
  return run(ws, f, nf, opt, 1.0);
}

Workspace& local_workspace() {
  thread_local Workspace ws;
  return ws;
}

}  // namespace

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
  to_double(image, ws_->img, "image");
  return detect_classic(*ws_, image.width, image.height, opt_);
}

Result Detector::detect(ImageView<const float> image, const GradientField& field) {
  return detect_field(*ws_, image, field, opt_);
}

Result detect(ImageView<const float> image, const Options& opt) {
  validate(opt);
  Workspace& ws = local_workspace();
  to_double(image, ws.img, "image");
  return detect_classic(ws, image.width, image.height, opt);
}

Result detect(ImageView<const std::uint8_t> image, const Options& opt) {
  validate(opt);
  Workspace& ws = local_workspace();
  to_double(image, ws.img, "image");
  return detect_classic(ws, image.width, image.height, opt);
}

Result detect(ImageView<const float> image, const GradientField& field, const Options& opt) {
  validate(opt);
  return detect_field(local_workspace(), image, field, opt);
}

}  // namespace dlsd::lsd
