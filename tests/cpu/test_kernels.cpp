// Layer kernels of the CPU engine: forward against naive double-precision references written
// here from the formulas (facts 1.2, 1.5), backward against central finite differences of
// L = sum(R * output) for a random R.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <random>
#include <vector>

#include "dlsd/cpu/kernels.hpp"
#include "dlsd/cpu/loss.hpp"
#include "dlsd/cpu/trainer.hpp"

namespace dlsd::cpu {
namespace {

std::vector<float> rnd(std::size_t n, std::mt19937& g, float lo = -1.f, float hi = 1.f) {
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (auto& x : v) x = u(g);
  return v;
}

double dot(const std::vector<float>& a, const std::vector<float>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += double(a[i]) * double(b[i]);
  return s;
}

// Checks analytic gradient `grad` of loss() w.r.t. `x` at `count` random entries (or all).
void check_fd(std::vector<float>& x, const std::vector<float>& grad, const std::function<double()>& loss,
              float eps, double tol, std::mt19937& g, std::size_t count = 24,
              const std::function<bool(std::size_t)>& skip = {}) {
  ASSERT_EQ(x.size(), grad.size());
  std::uniform_int_distribution<std::size_t> pick(0, x.size() - 1);
  const std::size_t n = std::min(count, x.size());
  for (std::size_t t = 0; t < n; ++t) {
    const std::size_t i = count >= x.size() ? t : pick(g);
    if (skip && skip(i)) continue;
    const float x0 = x[i];
    x[i] = x0 + eps;
    const double lp = loss();
    x[i] = x0 - eps;
    const double lm = loss();
    x[i] = x0;
    const double fd = (lp - lm) / (2.0 * double(eps));
    EXPECT_NEAR(grad[i], fd, tol * (1.0 + std::abs(fd))) << "entry " << i;
  }
}

std::vector<double> naive_conv3x3(const std::vector<float>& x, Shape s, const std::vector<float>& w,
                                  const std::vector<float>& b, int cout) {
  std::vector<double> y(std::size_t(s.n) * cout * s.plane());
  for (int n = 0; n < s.n; ++n)
    for (int co = 0; co < cout; ++co)
      for (int r = 0; r < s.h; ++r)
        for (int c = 0; c < s.w; ++c) {
          double acc = b.empty() ? 0.0 : b[std::size_t(co)];
          for (int ci = 0; ci < s.c; ++ci)
            for (int ky = 0; ky < 3; ++ky)
              for (int kx = 0; kx < 3; ++kx) {
                const int yy = r + ky - 1, xx = c + kx - 1;
                if (yy < 0 || yy >= s.h || xx < 0 || xx >= s.w) continue;
                acc += double(w[((std::size_t(co) * s.c + ci) * 3 + ky) * 3 + kx]) *
                       x[((std::size_t(n) * s.c + ci) * s.h + yy) * s.w + xx];
              }
          y[((std::size_t(n) * cout + co) * s.h + r) * s.w + c] = acc;
        }
  return y;
}

struct ConvCase {
  Shape s;
  int cout;
};

TEST(CpuKernels, Conv3x3ForwardMatchesNaive) {
  std::mt19937 g(1);
  // Both paths (direct AVX-512 where available, im2col + sgemm) on 1 and 2 threads. The cases
  // cover Cin = 1, rows narrower than a vector, every tile width, channel-block remainders, and a
  // wide image that splits the im2col into several bands of rows.
  const ConvCase cases[] = {{{2, 3, 7, 9}, 5},     {{1, 1, 5, 4}, 3},   {{2, 2, 1, 3}, 2},
                            {{1, 5, 6, 40}, 13},   {{1, 4, 3, 70}, 25}, {{2, 3, 4, 33}, 8},
                            {{1, 64, 20, 200}, 4}, {{2, 8, 9, 130}, 13}};
  // Modes: the CPU's direct kernel, Winograd, im2col + sgemm, the AVX2 direct kernel (on AVX-512
  // CPUs mode 0 runs the AVX-512 one); each path the CPU lacks falls back to the next one.
  for (const int mode : {0, 1, 2, 3})
    for (const int threads : {1, 2}) {
      const bool gemm = mode == 2;
      Workspace ws;
      ws.threads = threads;
      ws.force_gemm = gemm;
      ws.winograd_min_pixels = mode == 1 ? 1 : 0;
      if (mode == 3) ws.max_isa = Isa::avx2;
      for (const ConvCase& cc : cases) {
        const Shape s = cc.s;
        auto x = rnd(s.numel(), g), w = rnd(std::size_t(cc.cout) * s.c * 9, g),
             b = rnd(std::size_t(cc.cout), g);
        std::vector<float> y(std::size_t(s.n) * cc.cout * s.plane());
        conv3x3_forward(x.data(), s, w.data(), b.data(), cc.cout, y.data(), ws);
        const auto ref = naive_conv3x3(x, s, w, b, cc.cout);
        double max_err = 0, max_ref = 0;
        for (std::size_t i = 0; i < y.size(); ++i) {
          max_err = std::max(max_err, std::abs(y[i] - ref[i]));
          max_ref = std::max(max_ref, std::abs(ref[i]));
        }
        // Winograd F(4x4, 3x3) rounds a little more (its transforms scale values by up to ~10).
        const double tol = mode == 1 ? 1e-5 + 3e-5 * max_ref : 1e-4;
        EXPECT_LT(max_err, tol) << "shape " << s.n << "x" << s.c << "x" << s.h << "x" << s.w << " cout "
                                << cc.cout << " mode " << mode << " threads " << threads << " err "
                                << max_err;
        // Fused epilogue: relu then affine.
        std::vector<float> sc = rnd(std::size_t(cc.cout), g), sh = rnd(std::size_t(cc.cout), g);
        conv3x3_forward(x.data(), s, w.data(), b.data(), cc.cout, y.data(), ws, {true, sc.data(), sh.data()});
        max_err = 0;
        for (std::size_t i = 0; i < y.size(); ++i) {
          const std::size_t c = (i / s.plane()) % std::size_t(cc.cout);
          max_err = std::max(max_err, std::abs(y[i] - (std::max(ref[i], 0.0) * sc[c] + sh[c])));
        }
        EXPECT_LT(max_err, tol) << "epilogue, mode " << mode;
      }
    }
}

class Conv3x3Backward : public ::testing::TestWithParam<int> {};

TEST_P(Conv3x3Backward, MatchesFiniteDifferences) {
  std::mt19937 g(2);
  Workspace ws;
  ws.threads = GetParam() == 0 ? 1 : 2;
  ws.force_gemm = GetParam() == 2;
  ws.winograd_min_pixels = GetParam() == 3 ? 1 : 0;
  const Shape s{2, 3, 6, 21};
  const int cout = 4;
  auto x = rnd(s.numel(), g), w = rnd(std::size_t(cout) * s.c * 9, g), b = rnd(std::size_t(cout), g);
  const auto R = rnd(std::size_t(s.n) * cout * s.plane(), g);
  std::vector<float> y(R.size());
  auto loss = [&] {
    conv3x3_forward(x.data(), s, w.data(), b.data(), cout, y.data(), ws);
    return dot(y, R);
  };
  std::vector<float> dx(x.size()), dw(w.size(), 0.f), db(b.size(), 0.f);
  conv3x3_backward(x.data(), s, w.data(), cout, R.data(), dx.data(), dw.data(), db.data(), ws);
  check_fd(x, dx, loss, 1e-2f, 2e-3, g, x.size());
  check_fd(w, dw, loss, 1e-2f, 2e-3, g, w.size());
  check_fd(b, db, loss, 1e-2f, 2e-3, g, b.size());
}

// 0: 1 thread; 1: 2 threads; 2: 2 threads, im2col + sgemm forced; 3: 2 threads, Winograd.
INSTANTIATE_TEST_SUITE_P(CpuKernels, Conv3x3Backward, ::testing::Values(0, 1, 2, 3));

// Every conv path gives the same gradients on larger odd shapes (partial 4x4 tiles, several
// Winograd chunks, channel remainders); the sgemm path is the oracle (checked above by FD).
class Conv3x3BackwardPaths : public ::testing::TestWithParam<int> {};

TEST_P(Conv3x3BackwardPaths, Agree) {
  std::mt19937 g(12);
  // The second shape has runs of 16 tiles inside one tile row (the contiguous fast paths).
  const Shape s = GetParam() == 0 ? Shape{2, 16, 37, 45} : Shape{1, 5, 13, 133};
  const int cout = GetParam() == 0 ? 20 : 7;
  auto x = rnd(s.numel(), g), w = rnd(std::size_t(cout) * s.c * 9, g);
  const auto dy = rnd(std::size_t(s.n) * cout * s.plane(), g);
  std::vector<float> dx_ref(x.size()), dw_ref(w.size(), 0.f), db_ref(std::size_t(cout), 0.f);
  Workspace ref;
  ref.force_gemm = true;
  conv3x3_backward(x.data(), s, w.data(), cout, dy.data(), dx_ref.data(), dw_ref.data(), db_ref.data(), ref);
  for (const std::size_t wino : {std::size_t(0), std::size_t(1)}) {
    Workspace ws;
    ws.threads = 2;
    ws.winograd_min_pixels = wino;
    std::vector<float> dx(x.size()), dw(w.size(), 0.f), db(std::size_t(cout), 0.f);
    conv3x3_backward(x.data(), s, w.data(), cout, dy.data(), dx.data(), dw.data(), db.data(), ws);
    double edx = 0, mdx = 0, edw = 0, mdw = 0;
    for (std::size_t i = 0; i < dx.size(); ++i) {
      edx = std::max(edx, double(std::abs(dx[i] - dx_ref[i])));
      mdx = std::max(mdx, double(std::abs(dx_ref[i])));
    }
    for (std::size_t i = 0; i < dw.size(); ++i) {
      edw = std::max(edw, double(std::abs(dw[i] - dw_ref[i])));
      mdw = std::max(mdw, double(std::abs(dw_ref[i])));
    }
    EXPECT_LT(edx / mdx, 3e-5) << "winograd " << wino;
    EXPECT_LT(edw / mdw, 3e-5) << "winograd " << wino;
    for (int c = 0; c < cout; ++c) EXPECT_NEAR(db[std::size_t(c)], db_ref[std::size_t(c)], 1e-3);
  }
}

INSTANTIATE_TEST_SUITE_P(CpuKernels, Conv3x3BackwardPaths, ::testing::Values(0, 1));

TEST(CpuKernels, Conv1x1ForwardBackward) {
  std::mt19937 g(3);
  const Shape s{2, 5, 4, 3};
  const int cout = 2;
  auto x = rnd(s.numel(), g), w = rnd(std::size_t(cout) * s.c, g), b = rnd(std::size_t(cout), g);
  std::vector<float> y(std::size_t(s.n) * cout * s.plane());
  conv1x1_forward(x.data(), s, w.data(), b.data(), cout, y.data());
  for (int n = 0; n < s.n; ++n)
    for (int co = 0; co < cout; ++co)
      for (std::size_t p = 0; p < s.plane(); ++p) {
        double acc = b[std::size_t(co)];
        for (int ci = 0; ci < s.c; ++ci)
          acc += double(w[std::size_t(co) * s.c + ci]) * x[(std::size_t(n) * s.c + ci) * s.plane() + p];
        EXPECT_NEAR(y[(std::size_t(n) * cout + co) * s.plane() + p], acc, 1e-5);
      }
  const auto R = rnd(y.size(), g);
  auto loss = [&] {
    conv1x1_forward(x.data(), s, w.data(), b.data(), cout, y.data());
    return dot(y, R);
  };
  std::vector<float> dx(x.size()), dw(w.size(), 0.f), db(b.size(), 0.f);
  conv1x1_backward(x.data(), s, w.data(), cout, R.data(), dx.data(), dw.data(), db.data());
  check_fd(x, dx, loss, 1e-2f, 2e-3, g, x.size());
  check_fd(w, dw, loss, 1e-2f, 2e-3, g, w.size());
  check_fd(b, db, loss, 1e-2f, 2e-3, g, b.size());
}

// OpenBLAS's pthread pool spins in sched_yield after a multi-threaded call and takes a core from
// the engine's own threads (conv.cpp, single_threaded_blas): every sgemm caller must leave it at
// one thread. With the direct 3x3 kernel the 1x1 heads were the only caller in inference, and
// they did not, which cost a 640x480 image 0.5-1 s of system time in a batch.
extern "C" void openblas_set_num_threads(int);
extern "C" int openblas_get_num_threads(void);
TEST(CpuKernels, Conv1x1LeavesOpenBlasSingleThreaded) {
  const Shape s{1, 8, 64, 64};
  const int cout = 3;
  std::vector<float> x(s.numel(), 0.5f), w(std::size_t(cout) * s.c, 0.25f), y(std::size_t(cout) * s.plane());
  openblas_set_num_threads(2);  // what a fresh process has on a machine with 2 or more cores
  conv1x1_forward(x.data(), s, w.data(), nullptr, cout, y.data());
  EXPECT_EQ(openblas_get_num_threads(), 1);
  openblas_set_num_threads(2);
  std::vector<float> dx(x.size()), dw(w.size(), 0.f);
  conv1x1_backward(x.data(), s, w.data(), cout, y.data(), dx.data(), dw.data(), nullptr);
  EXPECT_EQ(openblas_get_num_threads(), 1);
}

TEST(CpuKernels, ReluBatchNormTrainForwardAndBackward) {
  std::mt19937 g(4);
  const Shape s{3, 4, 5, 3};
  auto z = rnd(s.numel(), g, -1.f, 2.f), gamma = rnd(4, g, 0.5f, 1.5f), beta = rnd(4, g);
  const auto R = rnd(s.numel(), g);
  std::vector<float> a(z.size()), out(z.size()), mean(4), var(4), invstd(4);
  auto run = [&] {
    for (std::size_t i = 0; i < z.size(); ++i) a[i] = std::max(z[i], 0.f);
    bn_train_forward(a.data(), s, gamma.data(), beta.data(), 1e-5f, out.data(), mean.data(), var.data(),
                     invstd.data());
    return dot(out, R);
  };
  run();
  // Forward vs a naive double computation.
  for (int c = 0; c < s.c; ++c) {
    double m = 0, v = 0;
    const double cnt = double(s.n) * double(s.plane());
    for (int n = 0; n < s.n; ++n)
      for (std::size_t p = 0; p < s.plane(); ++p) m += a[(std::size_t(n) * s.c + c) * s.plane() + p];
    m /= cnt;
    for (int n = 0; n < s.n; ++n)
      for (std::size_t p = 0; p < s.plane(); ++p) {
        const double d = a[(std::size_t(n) * s.c + c) * s.plane() + p] - m;
        v += d * d;
      }
    v /= cnt;
    EXPECT_NEAR(mean[std::size_t(c)], m, 1e-6);
    EXPECT_NEAR(var[std::size_t(c)], v, 1e-6);
    for (int n = 0; n < s.n; ++n)
      for (std::size_t p = 0; p < s.plane(); ++p) {
        const std::size_t i = (std::size_t(n) * s.c + c) * s.plane() + p;
        EXPECT_NEAR(out[i], gamma[std::size_t(c)] * (a[i] - m) / std::sqrt(v + 1e-5) + beta[std::size_t(c)],
                    1e-5);
      }
  }
  std::vector<float> dz(z.size()), dgamma(4, 0.f), dbeta(4, 0.f);
  bn_train_backward(a.data(), s, gamma.data(), mean.data(), invstd.data(), R.data(), dz.data(), dgamma.data(),
                    dbeta.data(), true);
  const float eps = 1e-2f;
  // Skip entries within eps of the ReLU kink.
  const auto zc = z;
  check_fd(z, dz, run, eps, 1e-2, g, z.size(), [&](std::size_t i) { return std::abs(zc[i]) < 2 * eps; });
  check_fd(gamma, dgamma, run, eps, 1e-3, g, 4);
  check_fd(beta, dbeta, run, eps, 1e-3, g, 4);
}

TEST(CpuKernels, ReluAffineIsEvalBatchNorm) {
  std::mt19937 g(5);
  const Shape s{2, 3, 2, 2};
  auto y = rnd(s.numel(), g);
  const auto y0 = y;
  const std::vector<float> scale{0.5f, -2.f, 1.f}, shift{0.1f, 0.f, -1.f};
  relu_affine_inplace(y.data(), s, scale.data(), shift.data());
  for (std::size_t i = 0; i < y.size(); ++i) {
    const std::size_t c = (i / s.plane()) % 3;
    EXPECT_FLOAT_EQ(y[i], std::max(y0[i], 0.f) * scale[c] + shift[c]);
  }
}

TEST(CpuKernels, AvgPoolFloorForwardBackward) {
  std::mt19937 g(6);
  const Shape s{2, 3, 7, 5};  // odd: the last row and column are dropped
  auto x = rnd(s.numel(), g);
  const Shape ys{2, 3, 3, 2};
  std::vector<float> y(ys.numel());
  avgpool2_forward(x.data(), s, y.data());
  for (int n = 0; n < 2; ++n)
    for (int c = 0; c < 3; ++c)
      for (int r = 0; r < 3; ++r)
        for (int q = 0; q < 2; ++q) {
          auto X = [&](int rr, int cc) { return x[((std::size_t(n) * 3 + c) * 7 + rr) * 5 + cc]; };
          const float ref =
              (X(2 * r, 2 * q) + X(2 * r, 2 * q + 1) + X(2 * r + 1, 2 * q) + X(2 * r + 1, 2 * q + 1)) / 4;
          EXPECT_NEAR(y[((std::size_t(n) * 3 + c) * 3 + r) * 2 + q], ref, 1e-6);
        }
  const auto R = rnd(y.size(), g);
  std::vector<float> dx(x.size(), 0.f);
  avgpool2_backward(s, R.data(), dx.data());
  auto loss = [&] {
    avgpool2_forward(x.data(), s, y.data());
    return dot(y, R);
  };
  check_fd(x, dx, loss, 1e-2f, 1e-3, g, x.size());
}

// PyTorch's bilinear rule with align_corners=False and a given size (facts 1.2), in double.
double naive_bilinear(const std::vector<float>& x, int h, int w, int oy, int ox, int ho, int wo) {
  auto src = [](int d, int in, int out) { return std::max((d + 0.5) * double(in) / double(out) - 0.5, 0.0); };
  const double sy = src(oy, h, ho), sx = src(ox, w, wo);
  const int y0 = std::min(int(sy), h - 1), x0 = std::min(int(sx), w - 1);
  const int y1 = std::min(y0 + 1, h - 1), x1 = std::min(x0 + 1, w - 1);
  const double ly = sy - y0, lx = sx - x0;
  auto X = [&](int r, int c) { return double(x[std::size_t(r) * w + c]); };
  return (1 - ly) * ((1 - lx) * X(y0, x0) + lx * X(y0, x1)) + ly * ((1 - lx) * X(y1, x0) + lx * X(y1, x1));
}

TEST(CpuKernels, UpsampleConcatForwardBackward) {
  std::mt19937 g(7);
  const Shape s{2, 3, 3, 2};
  const int ho = 7, wo = 5;  // non-integer scale factors, as with odd crops
  const Shape sk{2, 2, ho, wo};
  auto x = rnd(s.numel(), g), skip = rnd(sk.numel(), g);
  const int cy = 5;
  std::vector<float> cat(std::size_t(2) * cy * ho * wo);
  auto fwd = [&] {
    upsample_bilinear_forward(x.data(), s, ho, wo, cat.data(), std::size_t(cy) * ho * wo);
    copy_channels(skip.data(), sk, cat.data(), cy, 3);
  };
  fwd();
  for (int n = 0; n < 2; ++n)
    for (int c = 0; c < 3; ++c) {
      const std::vector<float> plane(x.begin() + (n * 3 + c) * 6, x.begin() + (n * 3 + c + 1) * 6);
      for (int r = 0; r < ho; ++r)
        for (int q = 0; q < wo; ++q)
          EXPECT_NEAR(cat[((std::size_t(n) * cy + c) * ho + r) * wo + q],
                      naive_bilinear(plane, 3, 2, r, q, ho, wo), 1e-5);
    }
  for (int n = 0; n < 2; ++n)
    for (int c = 0; c < 2; ++c)
      for (int p = 0; p < ho * wo; ++p)
        EXPECT_EQ(cat[(std::size_t(n) * cy + 3 + c) * ho * wo + p],
                  skip[(std::size_t(n) * 2 + c) * ho * wo + p]);
  const auto R = rnd(cat.size(), g);
  std::vector<float> dx(x.size(), 0.f), dskip(skip.size(), 0.f);
  upsample_bilinear_backward(s, ho, wo, R.data(), std::size_t(cy) * ho * wo, dx.data());
  add_channels_back(R.data(), cy, 3, sk, dskip.data());
  auto loss = [&] {
    fwd();
    return dot(cat, R);
  };
  check_fd(x, dx, loss, 1e-2f, 1e-3, g, x.size());
  check_fd(skip, dskip, loss, 1e-2f, 1e-3, g, skip.size());
}

TEST(CpuKernels, LossMatchesFormulaAndFiniteDifferences) {
  std::mt19937 g(8);
  const int n = 2;
  const std::size_t hw = 30;
  const float pi = std::numbers::pi_v<float>;
  auto dfn = rnd(n * hw, g, 0.f, 6.f), ll = rnd(n * hw, g, 0.f, pi);
  auto gdf = rnd(n * hw, g, 0.f, 8.f), gaf = rnd(n * hw, g, 0.f, pi);
  auto valid = rnd(n * hw, g, 0.f, 1.f);
  for (auto& v : valid) v = v < 0.2f ? 0.f : 1.f;
  gdf[3] = 0.f;  // target -log(1e-6)
  std::vector<float> g1(n * hw), g2(n * hw);
  auto loss = [&] {
    return deeplsd_loss(n, hw, dfn.data(), ll.data(), gdf.data(), gaf.data(), valid.data(), 5.f, nullptr,
                        nullptr)
        .total;
  };
  const LossValues l = deeplsd_loss(n, hw, dfn.data(), ll.data(), gdf.data(), gaf.data(), valid.data(), 5.f,
                                    g1.data(), g2.data());
  // Independent evaluation of facts 6.4.
  double tot = 0;
  for (int i = 0; i < n; ++i) {
    double cnt = 0, a = 0, b = 0;
    for (std::size_t j = 0; j < hw; ++j) {
      const std::size_t k = i * hw + j;
      const double m = valid[k] * (gdf[k] < 5.f ? 1.0 : 0.0);
      cnt += m;
      a += m * std::abs(dfn[k] + std::log(gdf[k] / 5.0 + 1e-6));
      const double d = double(ll[k]) - gaf[k];
      b += m * std::min(d * d, (std::numbers::pi - std::abs(d)) * (std::numbers::pi - std::abs(d)));
    }
    tot += (a + b) / std::max(cnt, 1.0) / n;
  }
  EXPECT_NEAR(l.total, tot, 1e-5);
  EXPECT_NEAR(l.total, l.df + l.angle, 1e-12);
  check_fd(dfn, g1, loss, 1e-3f, 1e-2, g, dfn.size());
  // Skip angles near the wrap-around kink |d| = pi/2.
  check_fd(ll, g2, loss, 1e-3f, 1e-2, g, ll.size(),
           [&](std::size_t k) { return std::abs(std::abs(ll[k] - gaf[k]) - pi / 2) < 1e-2f; });
}

TEST(CpuKernels, AdamMatchesPyTorchFormula) {
  std::vector<float> p{0.5f, -1.f, 2.f}, g{0.1f, -0.2f, 0.f}, m(3, 0.f), v(3, 0.f);
  const AdamOptions o;
  std::vector<double> pd(p.begin(), p.end()), md(3, 0), vd(3, 0);
  for (int t = 1; t <= 3; ++t) {
    adam_update(p.data(), g.data(), m.data(), v.data(), 3, t, o);
    for (int i = 0; i < 3; ++i) {
      md[i] = 0.9 * md[i] + 0.1 * g[i];
      vd[i] = 0.999 * vd[i] + 0.001 * g[i] * g[i];
      const double mh = md[i] / (1 - std::pow(0.9, t));
      pd[i] -= 1e-3 * mh / (std::sqrt(vd[i]) / std::sqrt(1 - std::pow(0.999, t)) + 1e-8);
    }
  }
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(p[i], pd[i], 1e-6);
  EXPECT_NEAR(p[0], 0.5 - 3e-3, 1e-6);  // step 1..3 move by lr each when g is constant
}

}  // namespace
}  // namespace dlsd::cpu
