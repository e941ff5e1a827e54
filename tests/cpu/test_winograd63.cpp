// Winograd F(6x6, 3x3) (src/cpu/conv_winograd63.cpp) against a naive double-precision 3x3
// convolution (facts 1.2: stride 1, zero padding 1, bias), with the fused epilogue (ReLU, then
// the eval-BN affine). Shapes cover widths and heights that are not multiples of 6 (virtual-row
// segments, dummy tiles, partial chunks), images narrower than one tile, Cin = 1, channel-block
// remainders, several tile rows per 16-tile vector, batches, and 1 / 2 threads. Also checks that
// the automatic choice (DLSD_CPU_WINOGRAD unset) and F(4x4) agree with the reference through the
// public conv3x3_forward.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <random>
#include <vector>

#include "conv_direct.hpp"
#include "conv_winograd63.hpp"
#include "dlsd/cpu/kernels.hpp"

namespace dlsd::cpu {
namespace {

std::vector<double> naive_conv3x3(const std::vector<float>& x, Shape s, const std::vector<float>& w,
                                  const std::vector<float>& b, int cout) {
  std::vector<double> y(std::size_t(s.n) * cout * s.plane());
  for (int n = 0; n < s.n; ++n)
    for (int co = 0; co < cout; ++co)
      for (int r = 0; r < s.h; ++r)
        for (int c = 0; c < s.w; ++c) {
          double acc = b[std::size_t(co)];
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

struct Case {
  Shape s;
  int cout;
};

// Largest error relative to the largest reference magnitude, over plain and epilogue outputs.
double rel_error(const Case& cc, int threads, std::mt19937& g, bool direct63) {
  const Shape s = cc.s;
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  std::vector<float> x(s.numel()), w(std::size_t(cc.cout) * s.c * 9), b(std::size_t(cc.cout)),
      sc(std::size_t(cc.cout)), sh(std::size_t(cc.cout));
  for (auto* v : {&x, &w, &b, &sc, &sh})
    for (auto& e : *v) e = u(g);
  const auto ref = naive_conv3x3(x, s, w, b, cc.cout);
  double max_ref = 0;
  for (double r : ref) max_ref = std::max(max_ref, std::abs(r));
  Workspace ws;
  ws.threads = threads;
  ws.winograd_min_pixels = 1;
  // NaN-filled output: every pixel must be written.
  std::vector<float> y(ref.size(), std::nanf(""));
  const Epilogue plain{}, fused{true, sc.data(), sh.data()};
  double err = 0;
  for (const Epilogue* ep : {&plain, &fused}) {
    std::fill(y.begin(), y.end(), std::nanf(""));
    if (direct63)
      detail::conv3x3_winograd63(x.data(), s, w.data(), b.data(), cc.cout, y.data(), *ep, ws);
    else
      conv3x3_forward(x.data(), s, w.data(), b.data(), cc.cout, y.data(), ws, *ep);
    for (std::size_t i = 0; i < y.size(); ++i) {
      const std::size_t c = (i / s.plane()) % std::size_t(cc.cout);
      const double want = ep->relu ? std::max(ref[i], 0.0) * sc[c] + sh[c] : ref[i];
      const double e = std::abs(double(y[i]) - want);
      err = std::max(err, std::isnan(y[i]) ? 1e30 : e);
    }
  }
  return err / std::max(max_ref, 1e-30);
}

const Case kCases[] = {
    {{1, 1, 5, 4}, 3},     {{2, 3, 7, 9}, 5},    {{1, 2, 1, 3}, 2},     {{1, 4, 13, 6}, 12},
    {{1, 5, 6, 40}, 13},   {{1, 3, 8, 8}, 25},   {{2, 8, 19, 22}, 24},  {{1, 16, 37, 101}, 7},
    {{1, 32, 12, 97}, 36}, {{2, 9, 50, 64}, 11}, {{1, 64, 20, 200}, 4}, {{1, 7, 96, 17}, 9},
    {{1, 24, 64, 64}, 40},
};

TEST(CpuWinograd63, MatchesNaiveOnOddShapes) {
  if (!detail::has_avx512()) GTEST_SKIP() << "F(6x6) kernel needs AVX-512F";
  std::mt19937 g(11);
  for (const int threads : {1, 2})
    for (const Case& cc : kCases) {
      const double e = rel_error(cc, threads, g, true);
      // F(6x6, 3x3) amplifies rounding more than F(4x4) (transform entries up to 5.25 and 32):
      // measured <= 1.3e-5 of the output range on these shapes (F(4x4): about 3x less).
      EXPECT_LT(e, 4e-5) << cc.s.n << "x" << cc.s.c << "x" << cc.s.h << "x" << cc.s.w << " -> " << cc.cout
                         << " threads " << threads;
    }
}

TEST(CpuWinograd63, EveryVariantThroughTheDispatcher) {
  if (!detail::has_avx512()) GTEST_SKIP() << "Winograd kernels need AVX-512F";
  std::mt19937 g(12);
  const char* saved = std::getenv("DLSD_CPU_WINOGRAD");
  const std::string keep = saved ? saved : "";
  for (const char* v : {"4", "6", ""}) {
    if (*v)
      setenv("DLSD_CPU_WINOGRAD", v, 1);
    else
      unsetenv("DLSD_CPU_WINOGRAD");
    for (const Case& cc : {kCases[6], kCases[9], kCases[12]})
      EXPECT_LT(rel_error(cc, 2, g, false), 4e-5) << "DLSD_CPU_WINOGRAD=" << v;
  }
  if (saved)
    setenv("DLSD_CPU_WINOGRAD", keep.c_str(), 1);
  else
    unsetenv("DLSD_CPU_WINOGRAD");
}

}  // namespace
}  // namespace dlsd::cpu
