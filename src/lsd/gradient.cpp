// Gradient and pseudo-ordering (IPOL 2012, sections 3.2 "Gradient computation" and 3.3
// "Gradient pseudo-ordering"; pytlsd's variant in docs/deeplsd-facts.md 4.2 and 4.4).
#include <algorithm>
#include <cmath>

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

void gradient(const double* img, int w, int h, Variant v, double threshold, Buf<double>& ang,
              Buf<double>& mag, Buf<double>* unit, int threads) {
  const std::size_t n = std::size_t(w) * h;
  ang.resize(n);
  mag.resize(n);
  if (unit) unit->resize(2 * n);
  const bool pyt = v == Variant::Pytlsd;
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
    }
  });
}

double max_magnitude(const double* mag, std::size_t n) {
  double m = 0;
  for (std::size_t i = 0; i < n; ++i) m = std::max(m, mag[i]);
  return m;
}

void pseudo_order(const Field& f, double max_grad, int n_bins, OrderBuffers& b, Buf<std::uint32_t>& list,
                  Buf<std::uint8_t>& used) {
  const int w = f.w, h = f.h;
  const std::size_t n = std::size_t(w) * h;
  used.resize(n);
  // Pass 1 (row-major, the only pass over the images): the `used` states, and the seed
  // candidates with their bin keys. The last row and column are never seeds (published
  // bounds, kept by pytlsd: facts 4.4 item 8). Keys count bins from the top, so that sorting by
  // increasing key emits the highest bin first.
  b.col_start.assign(std::size_t(w) + 1, 0);
  b.bin_start.assign(std::size_t(n_bins) + 1, 0);
  b.tmp_idx.resize(n);
  b.tmp_key.resize(n);
  std::size_t total = 0;
  for (int y = 0; y < h; ++y) {
    const std::size_t row = std::size_t(y) * w;
    const double* ar = f.ang + row;
    const double* mr = f.mag + row;
    std::uint8_t* ur = used.data() + row;
    for (int x = 0; x < w; ++x) ur[x] = ar[x] == kNotDefD ? kNoAngle : kNotUsed;
    if (y + 1 >= h) break;
    for (int x = 0; x + 1 < w; ++x) {
      if (ar[x] == kNotDefD) continue;
      unsigned bin = 0;
      if (max_grad > 0) {
        const double q = mr[x] * double(n_bins) / max_grad;
        bin = q >= double(n_bins - 1) ? unsigned(n_bins - 1) : unsigned(q);
      }
      const auto key = std::uint16_t(unsigned(n_bins - 1) - bin);
      b.tmp_idx[total] = std::uint32_t(row + x);
      b.tmp_key[total] = key;
      ++total;
      ++b.col_start[std::size_t(x) + 1];
      ++b.bin_start[std::size_t(key) + 1];
    }
  }
  // Pass 2: stable counting sort by column (row-major input: each column in increasing y).
  for (int x = 0; x < w; ++x) b.col_start[std::size_t(x) + 1] += b.col_start[std::size_t(x)];
  b.by_col.resize(total);
  b.bin.resize(total);
  for (std::size_t i = 0; i < total; ++i) {
    const std::uint32_t pos = b.col_start[b.tmp_idx[i] % std::uint32_t(w)]++;
    b.by_col[pos] = b.tmp_idx[i];
    b.bin[pos] = b.tmp_key[i];
  }
  // Pass 3: stable counting sort by bin (highest first): inside a bin, increasing x then y, the
  // insertion order of the published program.
  for (int k = 0; k < n_bins; ++k) b.bin_start[std::size_t(k) + 1] += b.bin_start[std::size_t(k)];
  list.resize(total);
  for (std::size_t i = 0; i < total; ++i) list[b.bin_start[b.bin[i]]++] = b.by_col[i];
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
