// LSD driver (IPOL 2012, Algorithm 1 "LSD"): scale, gradient, pseudo-order, then for each seed
// grow a region, approximate it by a rectangle, optionally refine it (LSD 1.6 density test),
// improve and validate it by its NFA.
#include <algorithm>
#include <cmath>
#include <limits>
#include <thread>

#include "dlsd/parallel.hpp"
#include "internal.hpp"

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Endpoints and width in the requested frame (docs/lsd.md "Pixel conventions").
// `external`: the field is given per pixel, so raw coordinates are the field's own pixel-centre
// coordinates; otherwise raw x is the position of a 2x2 window, whose centre sits at x + 0.5
// (forward window, LSD 1.6) or x - 0.5 (backward window, pytlsd) in pixel-centre coordinates
// of the sub-sampled image, whose sample x lies at x / scale in the input (the Gaussian
// sampler, IPOL 2012 section 3.1): so (raw + to_center) / scale is exact at every scale.
Detection make_detection(const Rect& r, double log_nfa, const Options& opt, double scale, bool external) {
  const double to_center = external ? 0.0 : opt.variant == Variant::Ipol16 ? 0.5 : -0.5;
  Coords c = opt.coords;
  if (c == Coords::Native) c = opt.variant == Variant::Ipol16 ? Coords::Lsd16 : Coords::Pytlsd;
  double pre = to_center, post = 0.0;
  if (c == Coords::PixelCorner) post = 0.5;
  // pytlsd prints raw / scale (no window offset): PixelCenter + 0.5 / scale on an image, the
  // field's own coordinates (PixelCenter) on an external field.
  if (c == Coords::Pytlsd && !external) pre = to_center + 0.5;
  Detection d;
  d.seg = {(r.x1 + pre) / scale + post, (r.y1 + pre) / scale + post, (r.x2 + pre) / scale + post,
           (r.y2 + pre) / scale + post};
  d.width = r.width / scale;
  d.p = r.p;
  d.log_nfa = log_nfa;
  return d;
}

int thread_count(const Options& o) {
  if (o.threads > 0) return o.threads;
  return int(std::max(1u, std::thread::hardware_concurrency()));
}

// Seeds come in pseudo-random image order, so each new region starts with cache misses. Two
// prefetch distances (speed only): far ahead the seed's `used` word; nearer, and only for
// seeds that are still unused, the `used` words of the rows above and below (region growing
// tests the neighbours from those words alone, region.cpp).
// Table size of log Gamma(i + 1) (64 KiB): most rectangles have fewer pixels.
constexpr int kLogFactorials = 8192;
#ifdef DLSD_LSD_ARCH_IS_fma
constexpr int kArchIndex = 1;
#else
constexpr int kArchIndex = 0;
#endif

constexpr std::size_t kPrefetchFar = 48, kPrefetchNear = 16;

void prefetch_seed(const Field& f, const std::uint16_t* used, std::uint32_t idx) {
  if (!is_free(used[idx])) return;
  const std::size_t w = std::size_t(f.w), i = idx;
  if (i >= w + 1) __builtin_prefetch(used + (i - w - 1));
  if (i + w + 1 < w * std::size_t(f.h)) __builtin_prefetch(used + (i + w - 1));
}

// The table of log Gamma(i + 1), made once per workspace (this build's arithmetic: a process
// runs one build, lsd.cpp).
LogFactorials log_factorials(Workspace& ws) {
  std::vector<double>& lf_table = ws.log_fact[kArchIndex];
  if (lf_table.empty()) fill_log_factorials(lf_table, kLogFactorials);
  return {lf_table.data(), int(lf_table.size())};
}

double rect_length(const Rect& r) {
  return std::hypot(r.x2 - r.x1, r.y2 - r.y1);
}

// The -log10(NFA) a candidate of rectangle length `len` must exceed on the second validation:
// epsilon's from second_min_length on, the stricter second_short_log_nfa below it
// (GradientField::second).
double second_log_eps(const FieldPlanes& p, double len, double log_eps) {
  return len >= p.second_min_length ? log_eps : std::max(log_eps, p.second_short_log_nfa);
}

// Seeds in pseudo-order -> validated segments. `f` drives growing and rectangles, `nf` the NFA.
// Two phases: (1) growing, rectangles and refinement, sequential because each region marks
// its pixels used; (2) rectangle improvement and NFA of every candidate, which reads only the
// fields (no `used`), so the candidates are independent and run on `threads` threads. The
// result is the sequential program's, in its order.
// `nf2`: the second validation (GradientField::second, thresholds `p2`) of the candidates that
// `nf` rejects; null without.
Result run(Workspace& ws, const Field& f, const Field& nf, const Options& opt, double scale, bool external,
           int threads, double max_grad, bool have_codes, const Field* nf2 = nullptr,
           const FieldPlanes* p2 = nullptr) {
  const double prec = kPi * opt.ang_th / 180.0;
  const double p = opt.ang_th / 180.0;
  const double logNT = lsd::log_tests(f.w, f.h);
  const int min_reg_size = int(-logNT / std::log10(p));
  const bool do_refine = opt.variant == Variant::Ipol16 && opt.density_th > 0;
  const std::size_t n = std::size_t(f.w) * f.h;
  pseudo_order(f, max_grad, opt.n_bins, ws.order, ws.list, ws.used, have_codes);
  if (ws.reg.size() < n) ws.reg.resize(n);
  ws.cands.clear();
  Rect rec{};
  const Tolerance tol(prec);
  const std::size_t n_list = ws.list.size();
  for (std::size_t li = 0; li < n_list; ++li) {
    if (li + kPrefetchFar < n_list) __builtin_prefetch(ws.used.data() + ws.list[li + kPrefetchFar]);
    if (li + kPrefetchNear < n_list) prefetch_seed(f, ws.used.data(), ws.list[li + kPrefetchNear]);
    const std::uint32_t idx = ws.list[li];
    if (!is_free(ws.used[idx])) continue;
    const int x = int(idx % std::uint32_t(f.w)), y = int(idx / std::uint32_t(f.w));
    int reg_size = 0;
    double reg_angle = 0;
    region_grow(x, y, f, ws.reg, reg_size, reg_angle, ws.used.data(), tol, min_reg_size);
    if (reg_size < min_reg_size) continue;
    region2rect(ws.reg.data(), reg_size, f, reg_angle, prec, p, rec);
    if (do_refine && !refine(ws.reg, reg_size, f, reg_angle, prec, p, rec, ws.used.data(), opt.density_th))
      continue;
    ws.cands.push_back(rec);
  }
  // The NFA of the growing field may pre-test alignment on the angle codes (nfa.cpp); their
  // state bits changed during growing, the code bits did not.
  Field nfc = nf;
  if (&nf == &f && f.has_units()) nfc.code = ws.used.data();
  std::vector<Rect>& cands = ws.cands;
  ws.cand_nfa.resize(cands.size());
  const LogFactorials lf = log_factorials(ws);
  ws.cand_second.assign(cands.size(), 0);  // 1: validated by nf2, 2: and deferred
  parallel_dynamic(int(cands.size()), threads, 16, [&](int i) {
    Rect& c = cands[std::size_t(i)];
    const Rect before = c;
    double nfa = rect_improve(c, nfc, logNT, opt.log_eps, lf);
    const double eps2 = nf2 ? second_log_eps(*p2, rect_length(before), opt.log_eps) : kInf;
    if (!(nfa > opt.log_eps) && std::isfinite(eps2)) {  // finite: nf2 given
      Rect r = before;  // the second validation improves the candidate as it came from growing
      const double n2 = rect_improve(r, *nf2, logNT, opt.log_eps, lf);
      if (n2 > eps2)
        c = r, nfa = n2, ws.cand_second[std::size_t(i)] = 1;
      else if (p2->defer_short && n2 > opt.log_eps)  // short and under eps2 (GradientField::defer_short)
        c = r, nfa = n2, ws.cand_second[std::size_t(i)] = 2;
    }
    ws.cand_nfa[std::size_t(i)] = nfa;
  });
  Result res;
  for (std::size_t i = 0; i < cands.size(); ++i)
    if (ws.cand_nfa[i] > opt.log_eps) {
      res.lines.push_back(make_detection(cands[i], ws.cand_nfa[i], opt, scale, external));
      res.lines.back().second = ws.cand_second[i] != 0;
      res.lines.back().deferred = ws.cand_second[i] == 2;
    }
  return res;
}

// rho = quant / sin(ang_th) (IPOL 2012 section 3.2; pytlsd hard-codes the same value).
double grad_threshold(const Options& opt) {
  return opt.quant / std::sin(kPi * opt.ang_th / 180.0);
}

}  // namespace

Result detect_classic(Workspace& ws, int w, int h, const Options& opt, const float* fin,
                      std::ptrdiff_t fstride) {
  if (w < 2 || h < 2) return {};
  const int thr = thread_count(opt);
  const double* src = ws.img.data();
  int sw = w, sh = h;
  if (opt.scale != 1.0) {
    if (fin)
      gaussian_sample(fin, fstride, w, h, opt.scale, opt.sigma_scale, ws.aux, ws.scaled, sw, sh, thr);
    else
      gaussian_sample(ws.img.data(), w, h, opt.scale, opt.sigma_scale, ws.aux, ws.scaled, sw, sh, thr);
    src = ws.scaled.data();
  }
  if (sw < 2 || sh < 2) return {};
  const double max_grad =
      gradient(src, sw, sh, opt.variant, grad_threshold(opt), nullptr, &ws.mag, &ws.unit, &ws.used, thr);
  // No stored angles: Field recomputes the few that are read from the image (internal.hpp).
  Field f{sw, sh, nullptr, ws.mag.data(), ws.unit.data()};
  f.img = src;
  f.pytlsd = opt.variant == Variant::Pytlsd;
  f.threshold = grad_threshold(opt);
  return run(ws, f, f, opt, opt.scale, false, thr, max_grad, true);
}

namespace {
// The external field's planes, read in place (Field::fmag / fang); with `units`, region
// growing takes the unit vectors of its angles (Field::unit_at).
Field external_field(const FieldPlanes& p, bool units) {
  Field f{p.w, p.h, nullptr, nullptr};
  f.fmag = p.mag;
  f.fang = p.ang;
  f.units_of_angles = units;
  return f;
}
// The field the NFA counts alignment in with grad_nfa: the real image's gradient at scale 1
// (facts 4.3), which lsd.cpp made or was given: its words pre-test alignment (nfa.cpp) and
// each angle the test needs exactly is computed from the image's window when read.
Field gradient_words_field(const FieldPlanes& p, const float* img, const std::uint16_t* words, bool pytlsd,
                           double offset) {
  Field f{p.w, p.h, nullptr, nullptr};
  f.fimg = img;
  f.code = words;
  f.pytlsd = pytlsd;
  f.offset = offset;
  return f;
}
Field nfa_field(const FieldPlanes& p) {
  return gradient_words_field(p, p.nfa_img, p.nfa_words, p.nfa_pytlsd, p.nfa_offset);
}
// The second validation's (GradientField::second).
Field nfa2_field(const FieldPlanes& p) {
  return gradient_words_field(p, p.nfa2_img, p.nfa2_words, p.nfa2_pytlsd, p.nfa2_offset);
}
}  // namespace

double nfa_angle_at(const float* img, const std::uint16_t* words, int w, bool pytlsd, std::size_t k) {
  Field f{w, 0, nullptr, nullptr};
  f.fimg = img;
  f.code = words;
  f.pytlsd = pytlsd;
  return f.angle_at(k);
}

void nfa_words(const float* img, int w, int h, const Options& opt, Buf<std::uint16_t>& words) {
  gradient(img, w, h, opt.variant, grad_threshold(opt), nullptr, nullptr, nullptr, &words, thread_count(opt));
}

Result detect_field(Workspace& ws, const FieldPlanes& p, const Options& opt) {
  if (p.w < 2 || p.h < 2) return {};
  const Field f = external_field(p, p.units);
  const double max_grad = max_magnitude(p.mag, std::size_t(p.w) * p.h);
  if (!opt.grad_nfa) return run(ws, f, f, opt, 1.0, true, thread_count(opt), max_grad, false);
  const Field nf = nfa_field(p);
  if (!p.nfa2_words) return run(ws, f, nf, opt, 1.0, true, thread_count(opt), max_grad, false);
  const Field nf2 = nfa2_field(p);
  return run(ws, f, nf, opt, 1.0, true, thread_count(opt), max_grad, false, &nf2, &p);
}

std::vector<double> rescore_field(Workspace& ws, const FieldPlanes& p, const Options& opt,
                                  const std::vector<Detection>& dets) {
  std::vector<double> out(dets.size(), 0.0);
  const int w = p.w, h = p.h;
  if (w < 2 || h < 2) return out;
  const Field nf = opt.grad_nfa ? nfa_field(p) : external_field(p, false);
  const bool second = opt.grad_nfa && p.nfa2_words;
  const Field nf2 = second ? nfa2_field(p) : Field{};
  const double logNT = lsd::log_tests(w, h);
  const LogFactorials lf = log_factorials(ws);
  for (std::size_t i = 0; i < dets.size(); ++i) {
    const Segment& s = dets[i].seg;
    const double len = std::hypot(s.x2 - s.x1, s.y2 - s.y1);
    if (!(len > 0) || !(dets[i].width > 0) || !(dets[i].p > 0)) continue;
    // region2rect's rectangle: endpoints along theta, the region's level-line direction, so
    // theta is the direction from (x1, y1) to (x2, y2).
    Rect r{};
    r.x1 = s.x1, r.y1 = s.y1, r.x2 = s.x2, r.y2 = s.y2;
    r.width = dets[i].width;
    r.x = (s.x1 + s.x2) / 2, r.y = (s.y1 + s.y2) / 2;
    r.theta = std::atan2(s.y2 - s.y1, s.x2 - s.x1);
    r.dx = std::cos(r.theta), r.dy = std::sin(r.theta);  // as region2rect makes them
    r.p = dets[i].p;
    r.prec = r.p * kPi;
    out[i] = rect_nfa(r, nf, logNT, lf);
    const double eps2 = second ? second_log_eps(p, len, opt.log_eps) : kInf;
    if (!(out[i] > opt.log_eps) && std::isfinite(eps2)) {  // finite: a second validation
      const double n2 = rect_nfa(r, nf2, logNT, lf);  // detect's rule (run)
      if (n2 > eps2) out[i] = n2;
    }
  }
  return out;
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
