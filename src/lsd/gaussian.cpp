// Gaussian sub-sampling (IPOL 2012, section 3.1 "Image scaling"): the image is filtered with a
// Gaussian of sigma = sigma_scale / scale (sigma_scale when scale >= 1) and sampled at
// x_in = x_out / scale. The kernel is re-centred on each sample's sub-pixel position, has
// half-size ceil(sigma * sqrt(2 * 3 * ln 10)) (truncated where it falls below 1e-3), is
// normalised to sum 1, and the image is extended symmetrically (period 2N). Separable: first
// along x (into `aux`, size ow x h), then along y. Taps are summed in increasing order so the
// result matches the published program to the last bit.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "dlsd/parallel.hpp"
#include "internal.hpp"

namespace dlsd::lsd::detail::DLSD_LSD_ARCH {
namespace {

// kL doubles (GCC/Clang vector extension; lane-wise IEEE operations): one AVX register in the
// FMA build, one SSE2 register in the generic one.
#if defined(__AVX__)
constexpr int kL = 4;
typedef double VL __attribute__((vector_size(32)));
#else
constexpr int kL = 2;
typedef double VL __attribute__((vector_size(16)));
#endif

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

namespace {

// in: row y at in + y * stride (float rows are converted to double exactly as they are read).
template <class T>
void sample(const T* in, std::ptrdiff_t stride, int w, int h, double scale, double sigma_scale,
            Buf<double>& aux, Buf<double>& out, int& ow, int& oh, int threads) {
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
    // kL rows at a time, interleaved (il[kL x + r] = row y + r, column x; zeros past the band):
    // each tap is then one kL-wide multiply-add for the rows, with the weight and index
    // shared; per output the taps are still summed in order, so the sums are the scalar loop's
    // bit for bit. (Only explicit vector code: GCC vectorises a scalar tap loop as an in-order
    // reduction without fused multiply-adds, which would change the FMA build's result.)
    std::vector<double> il(kL * std::size_t(w));
    for (int y = y0; y < y1; y += kL) {
      const int nr = std::min(kL, y1 - y);
      for (int x = 0; x < w; ++x)
        for (int r = 0; r < kL; ++r)
          il[kL * std::size_t(x) + std::size_t(r)] =
              r < nr ? double(in[std::ptrdiff_t(y + r) * stride + x]) : 0.0;
      double* dst = aux.data() + std::size_t(y) * ow;
      for (int x = 0; x < ow; ++x) {
        VL acc = {};
        for (int i = 0; i < n; ++i) {
          const std::size_t t = std::size_t(i) * stride_x + std::size_t(x);
          VL p;
          std::memcpy(&p, il.data() + kL * std::size_t(tx.idx[t]), sizeof p);
          acc += p * tx.k[t];
        }
        for (int r = 0; r < nr; ++r) dst[std::size_t(r) * ow + std::size_t(x)] = acc[r];
      }
    }
  });
  const int m = ty.n;
  parallel_bands(oh, threads, [&](int y0, int y1) {
    std::vector<const double*> rows(static_cast<std::size_t>(m));
    std::vector<double> kw(static_cast<std::size_t>(m));
    for (int y = y0; y < y1; ++y) {
      double* dst = out.data() + std::size_t(y) * ow;
      for (int i = 0; i < m; ++i) {
        const std::size_t t = std::size_t(i) * std::size_t(oh) + std::size_t(y);
        rows[std::size_t(i)] = aux.data() + std::size_t(ty.idx[t]) * ow;
        kw[std::size_t(i)] = ty.k[t];
      }
      // kL outputs at a time, their taps summed in order in registers: the same sums as the
      // per-pixel loop, bit for bit (the last group padded with zeros; explicit vector code
      // for the reason given above).
      for (int x = 0; x < ow; x += kL) {
        const int nx = std::min(kL, ow - x);
        VL acc = {};
        for (int i = 0; i < m; ++i) {
          VL v = {};
          if (nx == kL)
            std::memcpy(&v, rows[std::size_t(i)] + x, sizeof v);
          else
            for (int j = 0; j < nx; ++j) v[j] = rows[std::size_t(i)][x + j];
          acc += v * kw[std::size_t(i)];
        }
        if (nx == kL)
          std::memcpy(dst + x, &acc, sizeof acc);
        else
          for (int j = 0; j < nx; ++j) dst[x + j] = acc[j];
      }
    }
  });
}

}  // namespace

void gaussian_sample(const double* in, int w, int h, double scale, double sigma_scale, Buf<double>& aux,
                     Buf<double>& out, int& ow, int& oh, int threads) {
  sample(in, w, w, h, scale, sigma_scale, aux, out, ow, oh, threads);
}

void gaussian_sample(const float* in, std::ptrdiff_t stride, int w, int h, double scale, double sigma_scale,
                     Buf<double>& aux, Buf<double>& out, int& ow, int& oh, int threads) {
  sample(in, stride, w, h, scale, sigma_scale, aux, out, ow, oh, threads);
}

}  // namespace dlsd::lsd::detail::DLSD_LSD_ARCH
