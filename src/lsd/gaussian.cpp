// Gaussian sub-sampling (IPOL 2012, section 3.1 "Image scaling"): the image is filtered with a
// Gaussian of sigma = sigma_scale / scale (sigma_scale when scale >= 1) and sampled at
// x_in = x_out / scale. The kernel is re-centred on each sample's sub-pixel position, has
// half-size ceil(sigma * sqrt(2 * 3 * ln 10)) (truncated where it falls below 1e-3), is
// normalised to sum 1, and the image is extended symmetrically (period 2N). Separable: first
// along x (into `aux`, size ow x h), then along y. Taps are summed in increasing order so the
// result matches the published program to the last bit.
#include <cmath>

#include "internal.hpp"
#include "parallel.hpp"

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {
namespace {

// Tap-major: tap i of output o at [i * out_size + o], so that one tap of consecutive outputs is
// contiguous (the x pass then vectorises across outputs, keeping each output's tap order).
struct Taps {
  int n = 0;
  std::vector<double> k;  // weights
  std::vector<int> idx;   // source indices
};

// Kernels and (symmetrically folded) source indices of every output sample along one axis.
Taps make_taps(int in_size, int out_size, double scale, double sigma) {
  const int h = int(std::ceil(sigma * std::sqrt(2.0 * 3.0 * std::log(10.0))));
  Taps t;
  t.n = 2 * h + 1;
  t.k.resize(std::size_t(out_size) * t.n);
  t.idx.resize(std::size_t(out_size) * t.n);
  const int period = 2 * in_size;
  for (int o = 0; o < out_size; ++o) {
    const double xx = double(o) / scale;
    const int xc = int(std::floor(xx + 0.5));
    const double mean = double(h) + xx - double(xc);
    const auto at = [&](int i) { return std::size_t(i) * std::size_t(out_size) + std::size_t(o); };
    double sum = 0;
    for (int i = 0; i < t.n; ++i) {
      const double v = (double(i) - mean) / sigma;
      t.k[at(i)] = std::exp(-0.5 * v * v);
      sum += t.k[at(i)];
    }
    for (int i = 0; i < t.n; ++i) t.k[at(i)] /= sum;
    for (int i = 0; i < t.n; ++i) {
      int j = xc - h + i;
      while (j < 0) j += period;
      while (j >= period) j -= period;
      if (j >= in_size) j = period - 1 - j;
      t.idx[at(i)] = j;
    }
  }
  return t;
}

}  // namespace

void gaussian_sample(const double* in, int w, int h, double scale, double sigma_scale, Buf<double>& aux,
                     Buf<double>& out, int& ow, int& oh, int threads) {
  ow = int(std::ceil(w * scale));
  oh = int(std::ceil(h * scale));
  const double sigma = scale < 1.0 ? sigma_scale / scale : sigma_scale;
  const Taps tx = make_taps(w, ow, scale, sigma);
  const Taps ty = make_taps(h, oh, scale, sigma);
  aux.resize(std::size_t(ow) * h);
  out.resize(std::size_t(ow) * oh);
  const int n = tx.n;
  const std::size_t stride_x = std::size_t(ow);
  parallel_bands(h, threads, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const double* src = in + std::size_t(y) * w;
      double* dst = aux.data() + std::size_t(y) * ow;
      // Output-major: each output's taps summed in order; the independent outputs overlap in
      // the CPU (a tap-major gather loop measured slower).
      for (int x = 0; x < ow; ++x) {
        double s = 0;
        for (int i = 0; i < n; ++i) {
          const std::size_t t = std::size_t(i) * stride_x + std::size_t(x);
          s += src[tx.idx[t]] * tx.k[t];
        }
        dst[x] = s;
      }
    }
  });
  const int m = ty.n;
  parallel_bands(oh, threads, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      double* dst = out.data() + std::size_t(y) * ow;
      for (int x = 0; x < ow; ++x) dst[x] = 0.0;
      // Row-wise accumulation in tap order: same sums, same order as per-pixel loops.
      for (int i = 0; i < m; ++i) {
        const std::size_t t = std::size_t(i) * std::size_t(oh) + std::size_t(y);
        const double* src = aux.data() + std::size_t(ty.idx[t]) * ow;
        const double ki = ty.k[t];
        for (int x = 0; x < ow; ++x) dst[x] += src[x] * ki;
      }
    }
  });
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
