// Gradient and pseudo-ordering (IPOL 2012, sections 3.2 "Gradient computation" and 3.3
// "Gradient pseudo-ordering"; pytlsd's variant in docs/deeplsd-facts.md 4.2 and 4.4).
#include <cmath>
#include <limits>

#include "internal.hpp"
#include "parallel.hpp"

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {
namespace {

// One row of the 2x2 gradient. (a, b) are the upper row pixels x and x+1 of the window,
// (c, d) the lower ones: gx = (b + d) - (a + c), gy = (c + d) - (a + b), |g| = |(gx, gy)| / 2.
// Written with com1 = d - a and com2 = b - c as the published program does (same rounding).
// The level-line angle is the gradient angle minus 90 degrees: atan2(gx, -gy) for LSD 1.6;
// pytlsd negates both (atan2(-gx, gy)), which only flips the orientation (facts 4.4 item 2).
inline void grad_px(double a, double b, double c, double d, bool flip, double threshold, double& ang,
                    double& mag) {
  const double com1 = d - a, com2 = b - c;
  const double gx = com1 + com2, gy = com1 - com2;
  const double norm = std::sqrt((gx * gx + gy * gy) / 4.0);
  mag = norm;
  if (norm <= threshold)
    ang = kNotDefD;
  else
    ang = flip ? std::atan2(-gx, gy) : std::atan2(gx, -gy);
}

}  // namespace

void gradient(const double* img, int w, int h, Variant v, double threshold, std::vector<double>& ang,
              std::vector<double>& mag, int threads) {
  const std::size_t n = std::size_t(w) * h;
  ang.resize(n);
  mag.resize(n);
  const bool pyt = v == Variant::Pytlsd;
  parallel_bands(h, threads, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      double* ar = ang.data() + std::size_t(y) * w;
      double* mr = mag.data() + std::size_t(y) * w;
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
          grad_px(r0[x - 1], r0[x], r1[x - 1], r1[x], true, threshold, ar[x], mr[x]);
      } else {
        for (int x = 0; x + 1 < w; ++x)
          grad_px(r0[x], r0[x + 1], r1[x], r1[x + 1], false, threshold, ar[x], mr[x]);
        ar[w - 1] = kNotDefD, mr[w - 1] = 0.0;
      }
    }
  });
}

void pseudo_order(const Field& f, int n_bins, std::vector<std::uint16_t>& bins,
                  std::vector<std::uint32_t>& counts, std::vector<std::uint32_t>& list) {
  const int w = f.w, h = f.h;
  const std::size_t n = std::size_t(w) * h;
  double max_grad = 0;
  for (std::size_t i = 0; i < n; ++i) max_grad = std::max(max_grad, f.mag[i]);
  constexpr std::uint16_t kSkip = std::numeric_limits<std::uint16_t>::max();
  bins.resize(n);
  counts.assign(std::size_t(n_bins) + 1, 0);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = std::size_t(y) * w + x;
      // The last row and column are never seeds (published bounds, kept by pytlsd: 4.4 item 8).
      if (x >= w - 1 || y >= h - 1 || f.ang[i] == kNotDefD) {
        bins[i] = kSkip;
        continue;
      }
      unsigned b = 0;
      if (max_grad > 0) {
        const double q = f.mag[i] * double(n_bins) / max_grad;
        b = q >= double(n_bins) ? unsigned(n_bins - 1) : unsigned(q);
        if (b >= unsigned(n_bins)) b = unsigned(n_bins - 1);
      }
      bins[i] = std::uint16_t(b);
      ++counts[b];
    }
  }
  // Start offset of each bin, highest bin first.
  std::uint32_t off = 0;
  for (int b = n_bins - 1; b >= 0; --b) {
    const std::uint32_t c = counts[std::size_t(b)];
    counts[std::size_t(b)] = off;
    off += c;
  }
  list.resize(off);
  // Column-major scatter: inside a bin, increasing x, then y (published insertion order).
  for (int x = 0; x + 1 < w; ++x)
    for (int y = 0; y + 1 < h; ++y) {
      const std::size_t i = std::size_t(y) * w + x;
      if (bins[i] != kSkip) list[counts[bins[i]]++] = std::uint32_t(i);
    }
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
