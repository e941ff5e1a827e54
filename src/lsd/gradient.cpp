// Gradient and pseudo-ordering (IPOL 2012, sections 3.2 "Gradient computation" and 3.3
// "Gradient pseudo-ordering"; pytlsd's variant in docs/deeplsd-facts.md 4.2 and 4.4).
#include <algorithm>
#include <cmath>
#include <cstring>

#include "internal.hpp"
#include "parallel.hpp"

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {
namespace {

// One pixel of the 2x2 gradient. (a, b) are the upper row pixels x and x+1 of the window,
// (c, d) the lower ones: gx = (b + d) - (a + c), gy = (c + d) - (a + b), |g| = |(gx, gy)| / 2.
// Written with com1 = d - a and com2 = b - c as the published program does (same rounding).
// The level-line angle is the gradient angle minus 90 degrees: atan2(gx, -gy) for LSD 1.6;
// pytlsd negates both (atan2(-gx, gy)), which only flips the orientation (facts 4.4 item 2).
// u (optional) receives the level-line unit vector (cos, sin) of the angle.
inline void grad_px(double a, double b, double c, double d, bool flip, double threshold, double& ang,
                    double& mag, double* u) {
  const double com1 = d - a, com2 = b - c;
  double gx = com1 + com2, gy = com1 - com2;
  const double norm = std::sqrt((gx * gx + gy * gy) / 4.0);
  mag = norm;
  if (norm <= threshold) {
    ang = kNotDefD;
    return;
  }
  if (flip) gx = -gx, gy = -gy;
  ang = std::atan2(gx, -gy);
  if (u) {
    const double r = 2.0 * norm;
    u[0] = -gy / r;
    u[1] = gx / r;
  }
}

}  // namespace

double gradient(const double* img, int w, int h, Variant v, double threshold, Buf<double>& ang,
                Buf<double>& mag, Buf<double>* unit, Buf<std::uint16_t>* used, int threads) {
  const std::size_t n = std::size_t(w) * h;
  ang.resize(n);
  mag.resize(n);
  if (unit) unit->resize(2 * n);
  if (used) used->resize(n);
  const bool pyt = v == Variant::Pytlsd;
  std::vector<double> row_max(std::size_t(h), 0.0);  // per row, so that bands need no sharing
  parallel_bands(h, threads, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      double* ar = ang.data() + std::size_t(y) * w;
      double* mr = mag.data() + std::size_t(y) * w;
      double* ur = unit ? unit->data() + 2 * std::size_t(y) * w : nullptr;
      auto u_at = [ur](int x) { return ur ? ur + 2 * x : nullptr; };
      // Forward window (x..x+1, y..y+1) or backward window (x-1..x, y-1..y).
      const int yt = pyt ? y - 1 : y;
      if (yt < 0 || yt + 1 >= h) {
        for (int x = 0; x < w; ++x) ar[x] = kNotDefD, mr[x] = 0.0;
        continue;
      }
      const double* r0 = img + std::size_t(yt) * w;
      const double* r1 = r0 + w;
      if (pyt) {
        ar[0] = kNotDefD, mr[0] = 0.0;
        for (int x = 1; x < w; ++x)
          grad_px(r0[x - 1], r0[x], r1[x - 1], r1[x], true, threshold, ar[x], mr[x], u_at(x));
      } else {
        for (int x = 0; x + 1 < w; ++x)
          grad_px(r0[x], r0[x + 1], r1[x], r1[x + 1], false, threshold, ar[x], mr[x], u_at(x));
        ar[w - 1] = kNotDefD, mr[w - 1] = 0.0;
      }
      row_max[std::size_t(y)] = max_magnitude(mr, std::size_t(w));
    }
    if (used)  // the `used` words of the band (pseudo_order with have_codes)
      angle_codes(ang.data() + std::size_t(y0) * w, used->data() + std::size_t(y0) * w,
                  std::size_t(y1 - y0) * w);
  });
  return max_magnitude(row_max.data(), row_max.size());
}

double max_magnitude(const double* mag, std::size_t n) {
  // Four lanes (magnitudes are >= +0 and never NaN, so the maximum does not depend on the
  // order of the comparisons).
  typedef double V4 __attribute__((vector_size(32)));
  V4 m4 = {0.0, 0.0, 0.0, 0.0};
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    V4 v;
    std::memcpy(&v, mag + i, sizeof v);
    m4 = v > m4 ? v : m4;
  }
  double m = std::max(std::max(m4[0], m4[1]), std::max(m4[2], m4[3]));
  for (; i < n; ++i) m = std::max(m, mag[i]);
  return m;
}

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
  const double nb = double(n_bins);
  const unsigned top = unsigned(n_bins - 1);
  // Pass 1 (row-major, the only pass over the fields), in strips of kStrip rows: the `used`
  // words, the keys of the strip, and the histogram; then the strip's keys are transposed into
  // key_t (column-major, (w-1) x (h-1)) so that pass 2 reads them contiguously.
  for (int y0 = 0; y0 < h; y0 += kStrip) {
    const int y1 = std::min(h, y0 + kStrip);
    for (int y = y0; y < y1; ++y) {
      const std::size_t row = std::size_t(y) * w;
      const double* ar = f.ang + row;
      const double* mr = f.mag + row;
      std::uint16_t* ur = used.data() + row;
      if (!have_codes)
        for (int x = 0; x < w; ++x) ur[x] = ar[x] == kNotDefD ? kNoAngle : angle_code(ar[x]);
      if (y >= sh) continue;
      std::uint16_t* kr = b.strip.data() + std::size_t(y - y0) * w;
      for (int x = 0; x + 1 < w; ++x) {
        unsigned bin = 0;
        if (max_grad > 0) {
          const double q = mr[x] * nb / max_grad;
          bin = q >= double(top) ? top : unsigned(q);
        }
        kr[x] = std::uint16_t((ur[x] & kNoAngle) ? no_seed : top - bin);
      }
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
  // the insertion order of the published program). Branch-free: the non-seeds go to the last
  // bin, which the final resize drops.
  const std::size_t total = b.bin_start[no_seed];
  list.resize(std::size_t(w - 1) * sh);
  for (int x = 0; x + 1 < w; ++x) {
    const std::uint16_t* kc = b.key_t.data() + std::size_t(x) * sh;
    for (int y = 0; y < sh; ++y) list[b.bin_start[kc[y]]++] = std::uint32_t(std::size_t(y) * w + x);
  }
  list.resize(total);
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
