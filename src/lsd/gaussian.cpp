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

struct Taps {
  int n = 0;
  std::vector<double> k;  // n weights per output sample
  std::vector<int> idx;   // n source indices per output sample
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
    double* k = &t.k[std::size_t(o) * t.n];
    int* id = &t.idx[std::size_t(o) * t.n];
    double sum = 0;
    for (int i = 0; i < t.n; ++i) {
      const double v = (double(i) - mean) / sigma;
      k[i] = std::exp(-0.5 * v * v);
      sum += k[i];
    }
    for (int i = 0; i < t.n; ++i) k[i] /= sum;
    for (int i = 0; i < t.n; ++i) {
      int j = xc - h + i;
      while (j < 0) j += period;
      while (j >= period) j -= period;
      if (j >= in_size) j = period - 1 - j;
      id[i] = j;
    }
  }
  return t;
}

}  // namespace

void gaussian_sample(const double* in, int w, int h, double scale, double sigma_scale,
                     std::vector<double>& aux, std::vector<double>& out, int& ow, int& oh, int threads) {
  ow = int(std::ceil(w * scale));
  oh = int(std::ceil(h * scale));
  const double sigma = scale < 1.0 ? sigma_scale / scale : sigma_scale;
  const Taps tx = make_taps(w, ow, scale, sigma);
  const Taps ty = make_taps(h, oh, scale, sigma);
  aux.resize(std::size_t(ow) * h);
  out.resize(std::size_t(ow) * oh);
  const int n = tx.n;
  parallel_bands(h, threads, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const double* src = in + std::size_t(y) * w;
      double* dst = aux.data() + std::size_t(y) * ow;
      for (int x = 0; x < ow; ++x) {
        const double* k = &tx.k[std::size_t(x) * n];
        const int* id = &tx.idx[std::size_t(x) * n];
        double s = 0;
        for (int i = 0; i < n; ++i) s += src[id[i]] * k[i];
        dst[x] = s;
      }
    }
  });
  const int m = ty.n;
  parallel_bands(oh, threads, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      const double* k = &ty.k[std::size_t(y) * m];
      const int* id = &ty.idx[std::size_t(y) * m];
      double* dst = out.data() + std::size_t(y) * ow;
      for (int x = 0; x < ow; ++x) dst[x] = 0.0;
      // Row-wise accumulation in tap order: same sums, same order as per-pixel loops.
      for (int i = 0; i < m; ++i) {
        const double* src = aux.data() + std::size_t(id[i]) * ow;
        const double ki = k[i];
        for (int x = 0; x < ow; ++x) dst[x] += src[x] * ki;
      }
    }
  });
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
