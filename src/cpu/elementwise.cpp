// ReLU + BatchNorm (eval and train), average pooling, bilinear upsampling and concat, forward
// and backward (facts 1.2, 1.5).
#include <algorithm>
#include <cmath>
#include <cstring>

#include "dlsd/cpu/kernels.hpp"
#include "dlsd/parallel.hpp"

namespace dlsd::cpu {

void relu_affine_inplace(float* y, Shape s, const float* scale, const float* shift, int threads) {
  const std::size_t hw = s.plane();
  parallel_for(threads, std::size_t(s.n) * s.c, hw, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const int c = int(i % std::size_t(s.c));
      const float a = scale[c], m = shift[c];
      float* p = y + i * hw;
      for (std::size_t j = 0; j < hw; ++j) p[j] = std::max(p[j], 0.f) * a + m;
    }
  });
}

void relu_inplace(float* y, std::size_t n, int threads) {
  parallel_for(threads, n, 1, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) y[i] = std::max(y[i], 0.f);
  });
}

namespace {

// sum += sum_j x[j], dot += sum_j x[j] * g(j), with 16 float lanes per block of 256 values.
template <class G>
void lane_sums_of(const float* x, std::size_t n, double& sum, double& dot, G&& g) {
  constexpr std::size_t L = 16, B = 256;
  for (std::size_t j0 = 0; j0 < n; j0 += B) {
    const std::size_t j1 = std::min(n, j0 + B);
    float s[L] = {}, d[L] = {};
    std::size_t j = j0;
    for (; j + L <= j1; j += L)
      for (std::size_t l = 0; l < L; ++l) {
        s[l] += x[j + l];
        d[l] += x[j + l] * g(j + l);
      }
    for (; j < j1; ++j) {
      s[0] += x[j];
      d[0] += x[j] * g(j);
    }
    for (std::size_t l = 0; l < L; ++l) {
      sum += s[l];
      dot += d[l];
    }
  }
}

// sum += sum_j x[j], dot += sum_j x[j] * y[j].
void lane_sums(const float* x, const float* y, std::size_t n, double& sum, double& dot) {
  lane_sums_of(x, n, sum, dot, [y](std::size_t j) { return y[j]; });
}

// sum += sum_j dy[j], dot += sum_j dy[j] * (a[j] - mu) * is.
void lane_sums_xhat(const float* dy, const float* a, std::size_t n, float mu, float is, double& sum,
                    double& dot) {
  lane_sums_of(dy, n, sum, dot, [a, mu, is](std::size_t j) { return (a[j] - mu) * is; });
}

}  // namespace

void bn_train_forward(const float* a, Shape s, const float* gamma, const float* beta, float eps, float* out,
                      float* mean, float* var, float* invstd, int threads) {
  const std::size_t hw = s.plane();
  const double m = double(s.n) * double(hw);
  parallel_for(threads, std::size_t(s.c), std::size_t(s.n) * hw, [&](std::size_t cb, std::size_t ce) {
    for (std::size_t c = cb; c < ce; ++c) {
      // One pass for both moments: 16-lane float partials over blocks of 256 values (vectorized),
      // accumulated in double.
      double sum = 0, sq = 0;
      for (int n = 0; n < s.n; ++n)
        lane_sums(a + (std::size_t(n) * s.c + c) * hw, a + (std::size_t(n) * s.c + c) * hw, hw, sum, sq);
      const double mu = sum / m;
      const double v = std::max(sq / m - mu * mu, 0.0);
      const float is = float(1.0 / std::sqrt(v + double(eps)));
      mean[c] = float(mu);
      var[c] = float(v);
      invstd[c] = is;
      const float sc = gamma[c] * is, sh = beta[c] - float(mu) * sc;
      for (int n = 0; n < s.n; ++n) {
        const float* p = a + (std::size_t(n) * s.c + c) * hw;
        float* q = out + (std::size_t(n) * s.c + c) * hw;
        for (std::size_t j = 0; j < hw; ++j) q[j] = p[j] * sc + sh;
      }
    }
  });
}

void bn_train_backward(const float* a, Shape s, const float* gamma, const float* mean, const float* invstd,
                       const float* dy, float* da, float* dgamma, float* dbeta, bool relu_mask, int threads) {
  const std::size_t hw = s.plane();
  const double m = double(s.n) * double(hw);
  parallel_for(threads, std::size_t(s.c), std::size_t(s.n) * hw, [&](std::size_t cb, std::size_t ce) {
    for (std::size_t c = cb; c < ce; ++c) {
      const float mu = mean[c], is = invstd[c];
      double sdy = 0, sdyx = 0;
      for (int n = 0; n < s.n; ++n) {
        const std::size_t off = (std::size_t(n) * s.c + c) * hw;
        lane_sums_xhat(dy + off, a + off, hw, mu, is, sdy, sdyx);
      }
      dgamma[c] += float(sdyx);
      dbeta[c] += float(sdy);
      // da = gamma*is * (dy - sdy/M - xhat * sdyx/M)
      const float k = gamma[c] * is, mdy = float(sdy / m), mdyx = float(sdyx / m);
      for (int n = 0; n < s.n; ++n) {
        const std::size_t off = (std::size_t(n) * s.c + c) * hw;
        for (std::size_t j = 0; j < hw; ++j) {
          const float xh = (a[off + j] - mu) * is;
          float g = k * (dy[off + j] - mdy - xh * mdyx);
          if (relu_mask && !(a[off + j] > 0.f)) g = 0.f;
          da[off + j] = g;
        }
      }
    }
  });
}

void avgpool2_forward(const float* x, Shape xs, float* y, int threads) {
  const int ho = xs.h / 2, wo = xs.w / 2;
  parallel_for(threads, std::size_t(xs.n) * xs.c, xs.plane(), [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const float* p = x + i * xs.plane();
      float* q = y + i * std::size_t(ho) * wo;
      for (int r = 0; r < ho; ++r) {
        const float* r0 = p + std::size_t(2 * r) * xs.w;
        const float* r1 = r0 + xs.w;
        for (int c = 0; c < wo; ++c)
          q[std::size_t(r) * wo + c] = 0.25f * (r0[2 * c] + r0[2 * c + 1] + r1[2 * c] + r1[2 * c + 1]);
      }
    }
  });
}

void avgpool2_backward(Shape xs, const float* dy, float* dx, int threads) {
  const int ho = xs.h / 2, wo = xs.w / 2;
  parallel_for(threads, std::size_t(xs.n) * xs.c, xs.plane(), [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      float* p = dx + i * xs.plane();
      const float* q = dy + i * std::size_t(ho) * wo;
      for (int r = 0; r < ho; ++r) {
        float* r0 = p + std::size_t(2 * r) * xs.w;
        float* r1 = r0 + xs.w;
        for (int c = 0; c < wo; ++c) {
          const float g = 0.25f * q[std::size_t(r) * wo + c];
          r0[2 * c] += g;
          r0[2 * c + 1] += g;
          r1[2 * c] += g;
          r1[2 * c + 1] += g;
        }
      }
    }
  });
}

namespace {

// Source taps of the untiled resize in -> out (PyTorch upsample_bilinear2d, align_corners=False).
std::vector<net::LinearTap> taps(int in, int out) {
  return net::linear_taps(in, out, in, out, 0, 0);
}

}  // namespace

void upsample_bilinear_forward(const float* x, Shape xs, int ho, int wo, float* y, std::size_t y_batch_stride,
                               int threads) {
  upsample_bilinear_forward(x, xs, taps(xs.h, ho), taps(xs.w, wo), y, y_batch_stride, threads);
}

void upsample_bilinear_forward(const float* x, Shape xs, const std::vector<net::LinearTap>& ty,
                               const std::vector<net::LinearTap>& tx, float* y, std::size_t y_batch_stride,
                               int threads) {
  const int ho = int(ty.size()), wo = int(tx.size());
  const std::size_t ohw = std::size_t(ho) * wo;
  parallel_for(threads, std::size_t(xs.n) * xs.c, ohw, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const std::size_t n = i / std::size_t(xs.c), c = i % std::size_t(xs.c);
      const float* p = x + i * xs.plane();
      float* q = y + n * y_batch_stride + c * ohw;
      for (int r = 0; r < ho; ++r) {
        const net::LinearTap& a = ty[std::size_t(r)];
        const float* ra = p + std::size_t(a.i0) * xs.w;
        const float* rb = p + std::size_t(a.i1) * xs.w;
        for (int cc = 0; cc < wo; ++cc) {
          const net::LinearTap& t = tx[std::size_t(cc)];
          q[std::size_t(r) * wo + cc] =
              a.l0 * (t.l0 * ra[t.i0] + t.l1 * ra[t.i1]) + a.l1 * (t.l0 * rb[t.i0] + t.l1 * rb[t.i1]);
        }
      }
    }
  });
}

void upsample_bilinear_backward(Shape xs, int ho, int wo, const float* dy, std::size_t dy_batch_stride,
                                float* dx, int threads) {
  const auto ty = taps(xs.h, ho), tx = taps(xs.w, wo);
  const std::size_t ohw = std::size_t(ho) * wo;
  parallel_for(threads, std::size_t(xs.n) * xs.c, ohw, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const std::size_t n = i / std::size_t(xs.c), c = i % std::size_t(xs.c);
      float* p = dx + i * xs.plane();
      const float* q = dy + n * dy_batch_stride + c * ohw;
      for (int r = 0; r < ho; ++r) {
        const net::LinearTap& a = ty[std::size_t(r)];
        float* ra = p + std::size_t(a.i0) * xs.w;
        float* rb = p + std::size_t(a.i1) * xs.w;
        for (int cc = 0; cc < wo; ++cc) {
          const net::LinearTap& t = tx[std::size_t(cc)];
          const float g = q[std::size_t(r) * wo + cc];
          ra[t.i0] += a.l0 * t.l0 * g;
          ra[t.i1] += a.l0 * t.l1 * g;
          rb[t.i0] += a.l1 * t.l0 * g;
          rb[t.i1] += a.l1 * t.l1 * g;
        }
      }
    }
  });
}

void copy_channels(const float* x, Shape xs, float* y, int cy, int c0) {
  const std::size_t blk = std::size_t(xs.c) * xs.plane();
  for (int n = 0; n < xs.n; ++n)
    std::memcpy(y + (std::size_t(n) * cy + c0) * xs.plane(), x + std::size_t(n) * blk, sizeof(float) * blk);
}

void add_channels_back(const float* dy, int cy, int c0, Shape xs, float* dx, int threads) {
  const std::size_t blk = std::size_t(xs.c) * xs.plane();
  parallel_for(threads, std::size_t(xs.n) * blk, 1, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const std::size_t n = i / blk, j = i % blk;
      dx[i] += dy[(n * std::size_t(cy) + std::size_t(c0)) * xs.plane() + j];
    }
  });
}

}  // namespace dlsd::cpu
