// Direct 3x3 convolution, NCHW, AVX-512. Each register tile holds CB output channels x NV
// vectors of 16 consecutive output pixels of one row (CB * NV = 24 accumulators); the inner loop
// runs over input channels and the 9 taps: NV unaligned loads of a zero-padded input row and CB
// broadcast weights feed CB * NV FMAs. Zero padding is a padded copy of each input image
// ([Cin][H + 2][Wp]), so the kernel has no border cases. Work is split over (channel block, row).
// GCC 12 flags the intentionally undefined lanes inside avx512fintrin.h (a known false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include "conv_direct.hpp"

#include <immintrin.h>

#include <algorithm>
#include <cstring>

#include "dlsd/parallel.hpp"

namespace dlsd::cpu::detail {

bool has_avx512() {
  return __builtin_cpu_supports("avx512f");
}

void pad_image(const float* x, int c, int h, int w, float* xp, int hp, int wp, int threads) {
  const std::size_t plane_p = std::size_t(hp) * std::size_t(wp), hw = std::size_t(h) * std::size_t(w);
  parallel_for(threads, std::size_t(c), plane_p, [&](std::size_t b, std::size_t e) {
    for (std::size_t ci = b; ci < e; ++ci) {
      float* p = xp + ci * plane_p;
      std::memset(p, 0, sizeof(float) * std::size_t(wp));  // top border row
      for (int r = 0; r < h; ++r) {
        float* row = p + std::size_t(r + 1) * std::size_t(wp);
        row[0] = 0.f;
        std::memcpy(row + 1, x + ci * hw + std::size_t(r) * std::size_t(w), sizeof(float) * std::size_t(w));
        std::memset(row + 1 + w, 0, sizeof(float) * std::size_t(wp - 1 - w));
      }
      std::memset(p + std::size_t(h + 1) * std::size_t(wp), 0,
                  sizeof(float) * std::size_t(hp - h - 1) * std::size_t(wp));
    }
  });
}

namespace {

struct Geometry {
  int cin, h, w, wp;  // wp: padded row length
  std::size_t plane_p;
};

template <int NV, int CB>
__attribute__((target("avx512f"))) void tile(const float* xrow, const Geometry& g, const float* wk,
                                             const float* bias, int co0, int ncb, float* yrow, std::size_t hw,
                                             int x0, const Epilogue& ep) {
  __m512 acc[CB][NV];
#pragma GCC unroll 32
  for (int c = 0; c < CB; ++c)
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[c][v] = _mm512_set1_ps(bias[c]);
  for (int ci = 0; ci < g.cin; ++ci) {
    const float* xc = xrow + std::size_t(ci) * g.plane_p;
    const float* wc = wk + std::size_t(ci) * 9 * CB;
#pragma GCC unroll 3
    for (int ky = 0; ky < 3; ++ky)
#pragma GCC unroll 3
      for (int kx = 0; kx < 3; ++kx) {
        const float* src = xc + std::size_t(ky) * g.wp + kx;
        __m512 in[NV];
#pragma GCC unroll 4
        for (int v = 0; v < NV; ++v) in[v] = _mm512_loadu_ps(src + 16 * v);
        const float* wt = wc + (ky * 3 + kx) * CB;
#pragma GCC unroll 32
        for (int c = 0; c < CB; ++c) {
          const __m512 b = _mm512_set1_ps(wt[c]);
#pragma GCC unroll 4
          for (int v = 0; v < NV; ++v) acc[c][v] = _mm512_fmadd_ps(in[v], b, acc[c][v]);
        }
      }
  }
  const __m512 zero = _mm512_setzero_ps();
  for (int c = 0; c < ncb; ++c) {
    const int co = co0 + c;
    const __m512 sc = _mm512_set1_ps(ep.scale ? ep.scale[co] : 1.f);
    const __m512 sh = _mm512_set1_ps(ep.shift ? ep.shift[co] : 0.f);
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      const int left = g.w - x0 - 16 * v;
      if (left <= 0) break;
      __m512 r = acc[c][v];
      if (ep.relu) r = _mm512_max_ps(r, zero);
      if (ep.scale) r = _mm512_fmadd_ps(r, sc, sh);
      const __mmask16 m = left >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << left) - 1u);
      _mm512_mask_storeu_ps(yrow + std::size_t(c) * hw + 16 * v, m, r);
    }
  }
}

template <int NV, int CB>
void run(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y, const Epilogue& ep,
         Workspace& ws) {
  const int wp = (xs.w + 16 * NV - 1) / (16 * NV) * (16 * NV) + 16;
  const Geometry g{xs.c, xs.h, xs.w, wp, std::size_t(xs.h + 2) * std::size_t(wp)};
  const int ncob = (cout + CB - 1) / CB;
  // Packed weights [cob][ci][9][CB] (zero for channels past cout) and padded bias.
  ws.wpk.assign(std::size_t(ncob) * xs.c * 9 * CB, 0.f);
  ws.bpk.assign(std::size_t(ncob) * CB, 0.f);
  for (int co = 0; co < cout; ++co) {
    const int cb = co / CB, cc = co % CB;
    if (bias) ws.bpk[std::size_t(co)] = bias[co];
    for (int ci = 0; ci < xs.c; ++ci)
      for (int t = 0; t < 9; ++t)
        ws.wpk[((std::size_t(cb) * xs.c + ci) * 9 + t) * CB + cc] = w[(std::size_t(co) * xs.c + ci) * 9 + t];
  }
  ws.xpad.resize(std::size_t(xs.c) * g.plane_p);
  const std::size_t hw = xs.plane();
  for (int n = 0; n < xs.n; ++n) {
    const float* xn = x + std::size_t(n) * xs.c * hw;
    float* xp = ws.xpad.data();
    pad_image(xn, xs.c, xs.h, xs.w, xp, xs.h + 2, wp, ws.threads);
    float* yn = y + std::size_t(n) * cout * hw;
    const std::size_t items = std::size_t(ncob) * std::size_t(xs.h);
    const std::size_t cost = std::size_t(xs.c) * 9 * CB * std::size_t(wp);
    parallel_for(ws.threads, items, cost, [&](std::size_t b, std::size_t e) {
      for (std::size_t it = b; it < e; ++it) {
        const int cb = int(it / std::size_t(xs.h)), r = int(it % std::size_t(xs.h));
        const int co0 = cb * CB, ncb = std::min(CB, cout - co0);
        const float* wk = ws.wpk.data() + std::size_t(cb) * xs.c * 9 * CB;
        for (int x0 = 0; x0 < xs.w; x0 += 16 * NV)
          tile<NV, CB>(xp + std::size_t(r) * wp + x0, g, wk, ws.bpk.data() + std::size_t(co0), co0, ncb,
                       yn + std::size_t(co0) * hw + std::size_t(r) * xs.w + x0, hw, x0, ep);
      }
    });
  }
}

}  // namespace

void conv3x3_direct(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                    const Epilogue& ep, Workspace& ws) {
  // Pick the tile shape with the least padded work (all use 24 accumulators).
  auto waste = [&](int nv, int cb) {
    const long px = (xs.w + 16 * nv - 1) / (16 * nv) * (16 * nv);
    const long co = (cout + cb - 1) / cb * cb;
    return px * co;
  };
  const long c1 = waste(1, 24), c2 = waste(2, 12), c3 = waste(3, 8), c4 = waste(4, 6);
  const long best = std::min({c1, c2, c3, c4});
  if (best == c2)
    run<2, 12>(x, xs, w, bias, cout, y, ep, ws);
  else if (best == c3)
    run<3, 8>(x, xs, w, bias, cout, y, ep, ws);
  else if (best == c4)
    run<4, 6>(x, xs, w, bias, cout, y, ep, ws);
  else
    run<1, 24>(x, xs, w, bias, cout, y, ep, ws);
}

}  // namespace dlsd::cpu::detail
