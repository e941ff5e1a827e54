// Gradient and pseudo-ordering (IPOL 2012, sections 3.2 "Gradient computation" and 3.3
// "Gradient pseudo-ordering"; pytlsd's variant in docs/deeplsd-facts.md 4.2 and 4.4).
#include <algorithm>
#include <cmath>
#include <cstring>
#if defined(__AVX2__) && defined(__FMA__)
#include <immintrin.h>
#endif

#include "dlsd/parallel.hpp"
#include "internal.hpp"

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {
namespace {

// One pixel of the 2x2 gradient. (a, b) are the upper row pixels x and x+1 of the window,
// (c, d) the lower ones: gx = (b + d) - (a + c), gy = (c + d) - (a + b), |g| = |(gx, gy)| / 2.
// Written with com1 = d - a and com2 = b - c as the published program does (same rounding).
// The level-line angle is the gradient angle minus 90 degrees: atan2(gx, -gy) for LSD 1.6;
// pytlsd negates both (atan2(-gx, gy)), which only flips the orientation (facts 4.4 item 2).
// Returns false for NOTDEF (|g| <= threshold), else the atan2 arguments (ya, xa); u (optional)
// receives the level-line unit vector (cos, sin) of the angle.
inline bool grad_core(double a, double b, double c, double d, bool flip, double threshold, double& mag,
                      double& ya, double& xa, double* u) {
  const double com1 = d - a, com2 = b - c;
  double gx = com1 + com2, gy = com1 - com2;
  const double norm = std::sqrt((gx * gx + gy * gy) / 4.0);
  mag = norm;
  if (norm <= threshold) return false;
  if (flip) gx = -gx, gy = -gy;
  ya = gx;
  xa = -gy;
  if (u) {
    const double r = 2.0 * norm;
    u[0] = -gy / r;
    u[1] = gx / r;
  }
  return true;
}

typedef double V4 __attribute__((vector_size(32)));

// atan2(y, x) to 5e-7 rad, 4 lanes (x, y not both 0): octant reduction to t = min/max in
// [0, 1], and an odd polynomial of degree 13 for atan(t) (weighted least-squares fit; its
// error, checked on 2e6 points of [0, 1], is below 2.5e-7).
inline void atan2_approx(const V4& y, const V4& x, V4& out) {
  // (By reference: AVX vectors by value would change the ABI of the generic build.)
  const V4 ax = x < 0.0 ? -x : x, ay = y < 0.0 ? -y : y;
  const V4 mx = ax > ay ? ax : ay, mn = ax > ay ? ay : ax;
  const V4 t = mn / mx;
  const V4 t2 = t * t;
  V4 p = t2 * 0.006811775467214474 - 0.033604168880840904;
  p = p * t2 + 0.07962361611858879;
  p = p * t2 - 0.13233339273961436;
  p = p * t2 + 0.19807814929212933;
  p = p * t2 - 0.33317368005127534;
  p = p * t2 + 0.999996111548625;
  V4 r = p * t;
  r = ay > ax ? kPi / 2.0 - r : r;
  r = x < 0.0 ? kPi - r : r;
  out = y < 0.0 ? -r : r;
}

// ORs the angle codes of the atan2 arguments (ya, xa) into u (n words). The code of the
// approximate angle is within step/2 + 5e-7 rad of the exact angle (the margins of region.cpp
// and nfa.cpp allow for 1e-6); NOTDEF pixels carry (0, 1) and kNoAngle.
void approx_codes(const double* ya, const double* xa, std::uint16_t* u, int n) {
  for (int x = 0; x < n; x += 4) {
    const int m = std::min(4, n - x);
    V4 y4 = {0.0, 0.0, 0.0, 0.0}, x4 = {1.0, 1.0, 1.0, 1.0};
    if (m == 4) {
      std::memcpy(&y4, ya + x, sizeof y4);
      std::memcpy(&x4, xa + x, sizeof x4);
    } else {
      for (int j = 0; j < m; ++j) y4[j] = ya[x + j], x4[j] = xa[x + j];
    }
    V4 a4;
    atan2_approx(y4, x4, a4);
    const V4 q = a4 * kCodeScale + (double(kAngleCodes) + 0.5);
    for (int j = 0; j < m; ++j) u[x + j] = std::uint16_t(u[x + j] | (int(q[j]) & kCodeMask));
  }
}

#if defined(__AVX2__) && defined(__FMA__)
// grad_core on 4 consecutive windows (upper-left pixels r0 + x .. r0 + x + 3), for the rows
// without stored angles: the same operations lane by lane (the scalar build computes |g|^2 as
// fma(gx, gx, gy * gy) * 0.25 too; sqrt and division are correctly rounded), so the same bits.
// u is written for all four pixels (NOTDEF ones get values nobody reads).
// Float rows are converted to double on load (exact), as the scalar path converts each pixel.
inline __m256d load4(const double* p) {
  return _mm256_loadu_pd(p);
}
inline __m256d load4(const float* p) {
  return _mm256_cvtps_pd(_mm_loadu_ps(p));
}
template <class T>
inline void grad4(const T* r0, const T* r1, int x, bool flip, double threshold, double* mr, double* ur,
                  std::uint16_t* cr, double* ya, double* xa) {
  const __m256d a = load4(r0 + x), b = load4(r0 + x + 1);
  const __m256d c = load4(r1 + x), d = load4(r1 + x + 1);
  const __m256d com1 = _mm256_sub_pd(d, a), com2 = _mm256_sub_pd(b, c);
  __m256d gx = _mm256_add_pd(com1, com2), gy = _mm256_sub_pd(com1, com2);
  const __m256d n2 = _mm256_mul_pd(_mm256_fmadd_pd(gx, gx, _mm256_mul_pd(gy, gy)), _mm256_set1_pd(0.25));
  const __m256d norm = _mm256_sqrt_pd(n2);
  _mm256_storeu_pd(mr, norm);
  const __m256d def = _mm256_cmp_pd(norm, _mm256_set1_pd(threshold), _CMP_GT_OQ);
  if (flip) {
    const __m256d z = _mm256_setzero_pd();
    gx = _mm256_sub_pd(z, gx);
    gy = _mm256_sub_pd(z, gy);
  }
  const __m256d ngy = _mm256_sub_pd(_mm256_setzero_pd(), gy);  // -gy (exact negation)
  const __m256d r = _mm256_add_pd(norm, norm);                 // 2 * norm
  if (ur) {
    const __m256d u0 = _mm256_div_pd(ngy, r), u1 = _mm256_div_pd(gx, r);
    // interleave (u0[i], u1[i])
    const __m256d lo = _mm256_unpacklo_pd(u0, u1), hi = _mm256_unpackhi_pd(u0, u1);
    _mm256_storeu_pd(ur, _mm256_permute2f128_pd(lo, hi, 0x20));
    _mm256_storeu_pd(ur + 4, _mm256_permute2f128_pd(lo, hi, 0x31));
  }
  _mm256_storeu_pd(ya, _mm256_blendv_pd(_mm256_setzero_pd(), gx, def));
  _mm256_storeu_pd(xa, _mm256_blendv_pd(_mm256_set1_pd(1.0), ngy, def));
  const int m = _mm256_movemask_pd(def);
  for (int j = 0; j < 4; ++j) cr[j] = (m >> j) & 1 ? kNotUsed : kNoAngle;
}
#endif

}  // namespace

namespace {

// gradient() on double or float rows: every pixel value is converted to double before any
// arithmetic, so both give the same bits.
template <class T>
double gradient_of(const T* img, int w, int h, Variant v, double threshold, double* ang, Buf<double>* mag,
                   Buf<double>* unit, Buf<std::uint16_t>* used, int threads) {
  const std::size_t n = std::size_t(w) * h;
  if (mag) mag->resize(n);
  if (unit) unit->resize(2 * n);
  if (used) used->resize(n);
  const bool pyt = v == Variant::Pytlsd;
  std::vector<double> row_max(std::size_t(h), 0.0);  // per row, so that bands need no sharing
  parallel_bands(h, threads, [&](int y0, int y1) {
    std::vector<double> ya(std::size_t(w), 0.0), xa(std::size_t(w), 1.0);  // atan2 arguments
    std::vector<double> mrow(mag ? 0 : std::size_t(w));                    // without mag
    for (int y = y0; y < y1; ++y) {
      double* ar = ang ? ang + std::size_t(y) * w : nullptr;
      double* mr = mag ? mag->data() + std::size_t(y) * w : mrow.data();
      double* ur = unit ? unit->data() + 2 * std::size_t(y) * w : nullptr;
      std::uint16_t* cr = used ? used->data() + std::size_t(y) * w : nullptr;
      // Pixel x: magnitude, and either the exact angle (ar) or the `used` word's NOTDEF bit and
      // the atan2 arguments for its approximate code.
      auto px = [&](int x, double a, double b, double c, double d) {
        double yy = 0.0, xx = 1.0;
        const bool def = grad_core(a, b, c, d, pyt, threshold, mr[x], yy, xx, ur ? ur + 2 * x : nullptr);
        if (ar) ar[x] = def ? std::atan2(yy, xx) : kNotDefD;
        if (cr) cr[x] = def ? kNotUsed : kNoAngle;
        ya[std::size_t(x)] = def ? yy : 0.0;
        xa[std::size_t(x)] = def ? xx : 1.0;
      };
      auto notdef = [&](int x) {
        if (ar) ar[x] = kNotDefD;
        if (cr) cr[x] = kNoAngle;
        mr[x] = 0.0;
        ya[std::size_t(x)] = 0.0;
        xa[std::size_t(x)] = 1.0;
      };
      // Forward window (x..x+1, y..y+1) or backward window (x-1..x, y-1..y).
      const int yt = pyt ? y - 1 : y;
      if (yt < 0 || yt + 1 >= h) {
        for (int x = 0; x < w; ++x) notdef(x);
      } else {
        const T* r0 = img + std::size_t(yt) * w;
        const T* r1 = r0 + w;
        // Pixels x in [xb, xe) have windows starting at column x - off.
        const int off = pyt ? 1 : 0, xb = pyt ? 1 : 0, xe = pyt ? w : w - 1;
        int x = xb;
#if defined(__AVX2__) && defined(__FMA__)
        if (!ar && cr)
          for (; x + 4 <= xe; x += 4)
            grad4(r0, r1, x - off, pyt, threshold, mr + x, ur ? ur + 2 * x : nullptr, cr + x, ya.data() + x,
                  xa.data() + x);
#endif
        for (; x < xe; ++x)
          px(x, double(r0[x - off]), double(r0[x - off + 1]), double(r1[x - off]), double(r1[x - off + 1]));
        notdef(pyt ? 0 : w - 1);
      }
      row_max[std::size_t(y)] = max_magnitude(mr, std::size_t(w));
      if (cr) {  // the `used` words (pseudo_order with have_codes)
        if (ar)
          angle_codes(ar, cr, std::size_t(w));
        else
          approx_codes(ya.data(), xa.data(), cr, w);
      }
    }
  });
  return max_magnitude(row_max.data(), row_max.size());
}

}  // namespace

double gradient(const double* img, int w, int h, Variant v, double threshold, double* ang, Buf<double>* mag,
                Buf<double>* unit, Buf<std::uint16_t>* used, int threads) {
  return gradient_of(img, w, h, v, threshold, ang, mag, unit, used, threads);
}

double gradient(const float* img, int w, int h, Variant v, double threshold, double* ang, Buf<double>* mag,
                Buf<double>* unit, Buf<std::uint16_t>* used, int threads) {
  return gradient_of(img, w, h, v, threshold, ang, mag, unit, used, threads);
}

double max_magnitude(const float* mag, std::size_t n) {
  float m = 0;  // float to double is exact and monotonic: the same maximum as on doubles
  for (std::size_t i = 0; i < n; ++i) m = std::max(m, mag[i]);
  return double(m);
}

double max_magnitude(const double* mag, std::size_t n) {
  double m = 0;
  std::size_t i = 0;
#if defined(__AVX__)
  // Four lanes (magnitudes are >= +0 and never NaN, so the maximum does not depend on the
  // order of the comparisons).
  V4 m4 = {0.0, 0.0, 0.0, 0.0};
  for (; i + 4 <= n; i += 4) {
    V4 v;
    std::memcpy(&v, mag + i, sizeof v);
    m4 = v > m4 ? v : m4;
  }
  m = std::max(std::max(m4[0], m4[1]), std::max(m4[2], m4[3]));
#endif
  for (; i < n; ++i) m = std::max(m, mag[i]);
  return m;
}

namespace {

// The `used` words of one row of stored angles.
template <class T>
void codes_of(const T* __restrict ar, std::uint16_t* __restrict ur, int w) {
  // Both values computed and one selected (no branch), so that the loop vectorises.
  for (int x = 0; x < w; ++x) {
    const double a = double(ar[x]);
    const std::uint16_t c = angle_code(a);
    ur[x] = a == kNotDefD ? kNoAngle : c;
  }
}

// Pseudo-order keys of the seed candidates x < w - 1 of one row: bins count from the top, and
// pixels without an angle get n_bins (sorted last, then cut off).
template <class T>
void seed_keys(const T* mr, const std::uint16_t* ur, std::uint16_t* kr, int w, double max_grad, int n_bins) {
  const double nb = double(n_bins);
  const unsigned top = unsigned(n_bins - 1);
  for (int x = 0; x + 1 < w; ++x) {
    unsigned bin = 0;
    if (max_grad > 0) {
      const double q = double(mr[x]) * nb / max_grad;
      bin = q >= double(top) ? top : unsigned(q);
    }
    kr[x] = std::uint16_t((ur[x] & kNoAngle) ? unsigned(n_bins) : top - bin);
  }
}

}  // namespace

void pseudo_order(const Field& f, double max_grad, int n_bins, OrderBuffers& b, Buf<std::uint32_t>& list,
                  Buf<std::uint16_t>& used, bool have_codes) {
  const int w = f.w, h = f.h;
  const std::size_t n = std::size_t(w) * h;
  used.resize(n);
  if (w < 2 || h < 2) {
    list.clear();
    return;
  }
  const int sh = h - 1;  // seed rows and columns: the last ones are never seeds (published
                         // bounds, kept by pytlsd: facts 4.4 item 8)
  b.key_t.resize(std::size_t(w - 1) * sh);
  b.strip.resize(std::size_t(kStrip) * w);
  // Keys count bins from the top, so that sorting by increasing key emits the highest bin
  // first; pixels without an angle get key n_bins, a bin sorted last and then cut off.
  const std::size_t no_seed = std::size_t(n_bins);
  // Four histograms (by x mod 4): runs of equal keys would otherwise serialise on one counter.
  const std::size_t nh = no_seed + 2;
  b.hist.assign(4 * nh, 0);
  // Pass 1 (row-major, the only pass over the fields), in strips of kStrip rows: the `used`
  // words, the keys of the strip, and the histogram; then the strip's keys are transposed into
  // key_t (column-major, (w-1) x (h-1)) so that pass 2 reads them contiguously.
  for (int y0 = 0; y0 < h; y0 += kStrip) {
    const int y1 = std::min(h, y0 + kStrip);
    for (int y = y0; y < y1; ++y) {
      const std::size_t row = std::size_t(y) * w;
      std::uint16_t* ur = used.data() + row;
      if (!have_codes) {
        if (f.fang)
          codes_of(f.fang + row, ur, w);
        else
          codes_of(f.ang + row, ur, w);
      }
      if (y >= sh) continue;
      std::uint16_t* kr = b.strip.data() + std::size_t(y - y0) * w;
      if (f.fmag)
        seed_keys(f.fmag + row, ur, kr, w, max_grad, n_bins);
      else
        seed_keys(f.mag + row, ur, kr, w, max_grad, n_bins);
      for (int x = 0; x + 1 < w; ++x) ++b.hist[std::size_t(x & 3) * nh + kr[x] + 1];
    }
    const int ys = std::min(y1, sh);
    for (int x = 0; x + 1 < w; ++x) {
      std::uint16_t* dst = b.key_t.data() + std::size_t(x) * sh;
      for (int y = y0; y < ys; ++y) dst[y] = b.strip[std::size_t(y - y0) * w + std::size_t(x)];
    }
  }
  b.bin_start.assign(nh, 0);
  for (std::size_t k = 0; k <= no_seed; ++k)
    b.bin_start[k + 1] =
        b.bin_start[k] + b.hist[k + 1] + b.hist[nh + k + 1] + b.hist[2 * nh + k + 1] + b.hist[3 * nh + k + 1];
  // Pass 2: stable counting sort by key, column by column (inside a bin: increasing x, then y,
  // the insertion order of the published program). The non-seeds (key n_bins) are skipped:
  // they come in long runs along a column (a branch predicted right), whereas storing them
  // into one bin would chain every one of them on the same counter's store and load.
  const std::size_t total = b.bin_start[no_seed];
  list.resize(total);
  for (int x = 0; x + 1 < w; ++x) {
    const std::uint16_t* kc = b.key_t.data() + std::size_t(x) * sh;
    for (int y = 0; y < sh; ++y)
      if (kc[y] != no_seed) list[b.bin_start[kc[y]]++] = std::uint32_t(std::size_t(y) * w + x);
  }
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
