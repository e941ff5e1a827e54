// Internal building blocks of the LSD (not installed). Every function works on caller-owned
// buffers so that the driver (lsd.cpp) can reuse them between calls.
//
// These sources are compiled twice (src/lsd/CMakeLists.txt), into namespaces
// detail::generic (strict IEEE, no contraction) and, on x86-64, detail::fma (-mfma
// -ffp-contract=fast: a*b+c fused, as the reference binaries were built; docs/lsd.md
// "Exactness"). lsd.cpp picks one at run time.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "dlsd/lsd/lsd.hpp"
#include "workspace.hpp"

#ifndef DLSD_LSD_ARCH
#error "DLSD_LSD_ARCH must name the implementation namespace (generic or fma)"
#endif

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {

// Internal NOTDEF marker of angle images (the same value as the public kNotDef).
inline constexpr double kNotDefD = -1024.0;
// The constants of the published code's isaligned(): 3pi/2 and 2pi written to 11 decimals.
inline constexpr double k3Pi2 = 4.71238898038;
inline constexpr double k2Pi = 6.28318530718;
inline constexpr double kPi = 3.14159265358979323846;

// The `used` words' layout (region.cpp, below).
inline constexpr int kAngleCodes = 4096;
inline constexpr std::uint16_t kNotUsed = 0, kUsed = 1u << 12, kNoAngle = 1u << 13;
inline constexpr std::uint16_t kStateMask = kUsed | kNoAngle, kCodeMask = kAngleCodes - 1;

// A field of level-line angles (kNotDefD = undefined) and gradient magnitudes, row-major.
struct Field {
  int w = 0, h = 0;
  // Stored angles, or null: then each angle is recomputed from the 2x2 window of `img` when it
  // is read (angle_at), exactly as gradient() would have stored it. In classic mode region
  // growing and the NFA decide almost everything from the angle codes, so only a small
  // fraction of the angles is ever read and their atan2 is saved.
  const double* ang = nullptr;
  const double* mag = nullptr;
  // Optional level-line unit vectors (cos, sin), interleaved, for the defined pixels; they let
  // region growing test alignment without trigonometry (region.cpp). Null: exact path only.
  const double* u = nullptr;
  // Optional `used` words (angle codes, kNoAngle; internal.hpp) of this field, for the NFA's
  // pre-test (nfa.cpp). Set only where the angles lie in [-pi, 2pi].
  const std::uint16_t* code = nullptr;
  // Without stored angles: the image the gradient was computed on (w x h; fimg: float rows,
  // the NFA gradient of an external field), the window (pytlsd: backward and negated) and the
  // gradient threshold. Without mag, `code` marks NOTDEF (kNoAngle) instead of the threshold.
  const double* img = nullptr;
  const float* fimg = nullptr;
  bool pytlsd = false;
  double threshold = 0;
  // An external field given as float planes (detect on a GradientField), read where it lies:
  // each value converts exactly to the double a copy would have held, so no double copy of
  // the planes is made. When set they replace ang / mag.
  const float* fang = nullptr;
  const float* fmag = nullptr;
  // Without stored unit vectors u: true when region growing may use (cos a, sin a) of the
  // angles instead, computed when read (the external field, whose angles all lie in [-pi, 2pi];
  // a region reads them for its own pixels only, so this costs fewer cos / sin than a plane).
  bool units_of_angles = false;
  // The NFA field's pixel grid relative to the field whose rectangles it counts
  // (GradientField::nfa_offset): rect_nfa counts the pixels of the rectangle moved by it.
  double offset = 0;

  bool has_units() const { return u || units_of_angles; }
  void unit_at(std::size_t k, double& ux, double& uy) const {
    if (u) {
      ux = u[2 * k], uy = u[2 * k + 1];
    } else {
      const double a = angle_at(k);
      ux = std::cos(a), uy = std::sin(a);
    }
  }

  double mag_at(std::size_t k) const { return fmag ? double(fmag[k]) : mag[k]; }
  double angle_at(std::size_t k) const {
    if (fang) return fang[k];
    if (ang) return ang[k];
    // gradient(): NOTDEF where |g| <= threshold, and on the rows / columns without a window
    // (magnitude 0 there, and threshold >= 0).
    if (mag ? mag[k] <= threshold : (code[k] & kNoAngle) != 0) return kNotDefD;
    const std::size_t sw = std::size_t(w);
    const std::size_t k0 = pytlsd ? k - sw - 1 : k;  // upper-left pixel of the window
    auto px = [&](std::size_t i) { return fimg ? double(fimg[i]) : img[i]; };
    const double a = px(k0), b = px(k0 + 1), c = px(k0 + sw), d = px(k0 + sw + 1);
    const double com1 = d - a, com2 = b - c;  // as gradient.cpp's grad_px (no products)
    double gx = com1 + com2, gy = com1 - com2;
    if (pytlsd) gx = -gx, gy = -gy;
    return std::atan2(gx, -gy);
  }
  double angle(int x, int y) const { return angle_at(std::size_t(y) * w + x); }
};

// The angular distance of the published isaligned(): |theta - a|, folded once by 2pi when it
// exceeds 3pi/2 (a must be defined).
inline double aligned_dist(double a, double theta) {
  double d = theta - a;
  if (d < 0) d = -d;
  if (d > k3Pi2) {
    d -= k2Pi;
    if (d < 0) d = -d;
  }
  return d;
}

// True when the angle a is defined and within prec of theta (both in radians).
inline bool aligned(double a, double theta, double prec) {
  if (a == kNotDefD) return false;
  return aligned_dist(a, theta) <= prec;
}

// --- gaussian.cpp ----------------------------------------------------------------------------
// Gaussian sub-sampling by `scale` (IPOL 2012 section 3.1): separable, kernel re-centred per
// output sample, symmetric boundary. out is resized to ceil(w*scale) x ceil(h*scale).
void gaussian_sample(const double* in, int w, int h, double scale, double sigma_scale, Buf<double>& aux,
                     Buf<double>& out, int& ow, int& oh, int threads);
// The same on float rows (row y at in + y * stride), read directly (same result as converting
// the image to double first).
void gaussian_sample(const float* in, std::ptrdiff_t stride, int w, int h, double scale, double sigma_scale,
                     Buf<double>& aux, Buf<double>& out, int& ow, int& oh, int threads);

// --- gradient.cpp ----------------------------------------------------------------------------
// 2x2 gradient: Ipol16 uses the forward window (NOTDEF on the last row/column), Pytlsd the
// backward window (NOTDEF on row 0 and column 0). Angles with |g| <= threshold are NOTDEF.
// unit (optional) receives the level-line unit vectors of the defined pixels, used (optional)
// the `used` words (kNoAngle or the angle code, region.cpp). Returns the largest magnitude
// (max_magnitude of mag, found while the rows are in cache).
// ang (optional) receives the exact angles; without it the `used` codes are computed from an
// approximation of atan2 (gradient.cpp; the angles are then recomputed on demand, Field).
// mag may be null when only the angles are wanted (the NFA field of grad_nfa). img may be float
// rows (the external-field mode's image, read without a double copy; same result).
// ang, when given, points to w * h doubles.
double gradient(const double* img, int w, int h, Variant v, double threshold, double* ang, Buf<double>* mag,
                Buf<double>* unit, Buf<std::uint16_t>* used, int threads);
double gradient(const float* img, int w, int h, Variant v, double threshold, double* ang, Buf<double>* mag,
                Buf<double>* unit, Buf<std::uint16_t>* used, int threads);

// Largest magnitude (0 for an empty or all-zero field).
double max_magnitude(const double* mag, std::size_t n);
double max_magnitude(const float* mag, std::size_t n);

// Pseudo-ordering: indices y*w+x of the pixels with a defined angle and x < w-1, y < h-1,
// by decreasing bin of magnitude (n_bins bins up to max_grad), inside a bin by increasing x,
// then y (the order of the published code). Also initialises `used` (kNoAngle, or the angle
// code and kNotUsed) unless have_codes (gradient() wrote it).
void pseudo_order(const Field& f, double max_grad, int n_bins, OrderBuffers& bufs, Buf<std::uint32_t>& list,
                  Buf<std::uint16_t>& used, bool have_codes);

// --- region.cpp ------------------------------------------------------------------------------
// The `used` image, one 16-bit word per pixel: bits 0-11 the pixel's level-line angle rounded
// to 4096 steps of the circle (kAngleCodes, region.cpp's pre-test), bit 12 used, bit 13 NOTDEF.
// Region growing reads a candidate's state and approximate angle with one 2-byte load from an
// image that mostly stays in the L2 cache.
// (kAngleCodes, kNotUsed, kUsed, kNoAngle, kStateMask, kCodeMask: above, before Field.)
inline bool is_free(std::uint16_t c) {
  return (c & kStateMask) == 0;
}
inline void set_unused(std::uint16_t& c) {
  c = std::uint16_t(c & ~kUsed);
}
// The angle code of a (radians): round(a / step) mod 4096, step = 2pi / 4096; |a - code*step|
// <= step/2 (mod 2pi) up to 1e-12 for -pi <= a <= 2pi, the range region growing's pre-test
// is used for (internal.hpp Field::u). Other values are clamped (no overflow).
inline constexpr double kCodeScale = double(kAngleCodes) / 6.283185307179586;
inline std::uint16_t angle_code(double a) {
  a = a > -4.0 ? a : -4.0;
  a = a < 8.0 ? a : 8.0;
  // a * 4096/2pi + 0.5 + 4096 > 0, so truncation is floor (round half up of a / step).
  const int q = int(a * kCodeScale + (double(kAngleCodes) + 0.5));
  return std::uint16_t(q & kCodeMask);
}

// `used` words of n angles in [-pi, 2pi] or kNotDefD (kNoAngle; its code bits are then
// unspecified): the same codes as angle_code, without the clamp, so that the loop vectorises.
inline void angle_codes(const double* __restrict a, std::uint16_t* __restrict u, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const int q = int(a[i] * kCodeScale + (double(kAngleCodes) + 0.5));
    u[i] = std::uint16_t((q & kCodeMask) | (a[i] == kNotDefD ? kNoAngle : 0));
  }
}

// An angle tolerance with its tangent and cosine (computed once per detection, not per region).
struct Tolerance {
  double prec, tp, cp;
  explicit Tolerance(double p) : prec(p), tp(std::tan(p)), cp(std::cos(p)) {}
};

// Grows the region of (x, y): 8-connected pixels aligned with the running mean angle.
// reg_angle (the mean angle) is computed only when reg_size >= angle_min_size (callers drop
// smaller regions; this saves the seed's cache miss on most of them).
void region_grow(int x, int y, const Field& f, RegionBuf& reg, int& reg_size, double& reg_angle,
                 std::uint16_t* used, const Tolerance& tol, int angle_min_size);
// Rectangle approximation of a region (magnitude-weighted centre and principal axis).
void region2rect(const Pt* reg, int reg_size, const Field& f, double reg_angle, double prec, double p,
                 Rect& rec);
// Density refinement of LSD 1.6 (reduce tolerance, then radius). False: region rejected.
bool refine(RegionBuf& reg, int& reg_size, const Field& f, double reg_angle, double prec, double p, Rect& rec,
            std::uint16_t* used, double density_th);

// --- nfa.cpp ---------------------------------------------------------------------------------
// -log10(NFA) of n points of which k aligned, with probability p, for logNT tests.
// lf (optional): the table of log Gamma(i + 1), i < lf.size (fill_log_factorials), which the
// NFA needs three times per call; other values are computed.
struct LogFactorials {
  const double* v = nullptr;
  int size = 0;
};
void fill_log_factorials(std::vector<double>& table, int size);
double nfa(int n, int k, double p, double logNT, const LogFactorials& lf = {});
// -log10(NFA) of the rectangle, alignment counted in `ang` (w x h).
double rect_nfa(const Rect& r, const Field& nf, double logNT, const LogFactorials& lf = {});
// Tries finer precisions and narrower / shifted rectangles; returns the best -log10(NFA).
double rect_improve(Rect& rec, const Field& nf, double logNT, double log_eps, const LogFactorials& lf = {});

// --- core.cpp --------------------------------------------------------------------------------
// Classic detection on ws.img (w x h, doubles): scale, gradient, detect. With fin (and
// opt.scale != 1), the float image fin (row stride fstride) is sub-sampled instead of ws.img.
Result detect_classic(Workspace& ws, int w, int h, const Options& opt, const float* fin = nullptr,
                      std::ptrdiff_t fstride = 0);
// External field p (lsd.cpp checked it), its unit vectors in ws.unit (empty: exact growing
// only); with opt.grad_nfa the NFA counts alignment in the gradient of p.nfa_img.
Result detect_field(Workspace& ws, const FieldPlanes& p, const Options& opt);
// -log10(NFA) of each detection's rectangle, counted as detect_field validates (the field, or
// with opt.grad_nfa the gradient of p.nfa_img); seg in the field's coordinates.
std::vector<double> rescore_field(Workspace& ws, const FieldPlanes& p, const Options& opt,
                                  const std::vector<Detection>& dets);
// The `used`-style words of grad_nfa's image gradient (lsd::nfa_gradient) of float rows img
// (w x h): kNoAngle where NOTDEF, else the code of the angle (approximate atan2, gradient.cpp).
void nfa_words(const float* img, int w, int h, const Options& opt, Buf<std::uint16_t>& words);
// Pixel k's angle in that gradient (Field::angle_at on it): kNotDefD or the exact angle.
double nfa_angle_at(const float* img, const std::uint16_t* words, int w, bool pytlsd, std::size_t k);

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
