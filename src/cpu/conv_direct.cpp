// Direct 3x3 convolution, NCHW, AVX-512 or AVX2 + FMA. Each register tile holds CB output
// channels x NV vectors of L consecutive output pixels of one row (24 accumulators of 16 lanes
// with AVX-512's 32 registers, 12 of 8 lanes with AVX2's 16); the inner loop runs over input
// channels and the 9 taps: NV unaligned loads of a zero-padded input row and CB broadcast weights
// feed CB * NV FMAs (conv_direct_tile.inc). Zero padding is a padded copy of each input image
// ([H + 2][Cin][Wp]), so the kernel has no border cases. Work is split over (channel block, row).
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

bool has_avx2() {
  return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}

Isa best_isa() {
  return has_avx512() ? Isa::avx512 : has_avx2() ? Isa::avx2 : Isa::none;
}
void pad_rows(const float* x, int c, int h, int w, int r0, int rows, float* xp, int wp, int threads) {
  const std::size_t hw = std::size_t(h) * std::size_t(w), row_p = std::size_t(c) * std::size_t(wp);
  parallel_for(threads, std::size_t(rows + 2), row_p, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      float* p = xp + i * row_p;
      const int sy = r0 - 1 + int(i);
      if (sy < 0 || sy >= h) {  // border rows
        std::memset(p, 0, sizeof(float) * row_p);
        continue;
      }
      for (int ci = 0; ci < c; ++ci, p += wp) {
        p[0] = 0.f;
        std::memcpy(p + 1, x + std::size_t(ci) * hw + std::size_t(sy) * std::size_t(w),
                    sizeof(float) * std::size_t(w));
        std::memset(p + 1 + w, 0, sizeof(float) * std::size_t(wp - 1 - w));
      }
    }
  });
}

namespace {

// The padded copy is row-interleaved, [H + 2][Cin][Wp]: the 3 x Cin input rows of an output row
// are one contiguous run, not 3 x Cin rows a plane apart (which cost a TLB miss per channel and
// defeat the hardware prefetcher: 1.5-2x slower with AVX2 on an AMD EPYC).
struct Geometry {
  int cin, h, w, wp;       // wp: padded row length (the channel stride)
  std::size_t row_stride;  // cin * wp
};

#define DLSD_AVX512 __attribute__((target("avx512f"), always_inline)) static inline
struct Avx512Ops {
  using V = __m512;
  static constexpr int L = 16;
  DLSD_AVX512 V load(const float* p) { return _mm512_loadu_ps(p); }
  DLSD_AVX512 V set1(float v) { return _mm512_set1_ps(v); }
  DLSD_AVX512 V fma(V a, V b, V c) { return _mm512_fmadd_ps(a, b, c); }
  DLSD_AVX512 V relu(V a) { return _mm512_max_ps(a, _mm512_setzero_ps()); }
  // Stores the first min(left, 16) lanes.
  DLSD_AVX512 void store(float* p, V v, int left) {
    _mm512_mask_storeu_ps(p, left >= 16 ? __mmask16(0xFFFF) : __mmask16((1u << left) - 1u), v);
  }
};
#undef DLSD_AVX512

#define DLSD_AVX2 __attribute__((target("avx2,fma"), always_inline)) static inline
struct Avx2Ops {
  using V = __m256;
  static constexpr int L = 8;
  DLSD_AVX2 V load(const float* p) { return _mm256_loadu_ps(p); }
  DLSD_AVX2 V set1(float v) { return _mm256_set1_ps(v); }
  DLSD_AVX2 V fma(V a, V b, V c) { return _mm256_fmadd_ps(a, b, c); }
  DLSD_AVX2 V relu(V a) { return _mm256_max_ps(a, _mm256_setzero_ps()); }
  DLSD_AVX2 void store(float* p, V v, int left) {
    if (left >= 8) return _mm256_storeu_ps(p, v);
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    _mm256_maskstore_ps(p, _mm256_cmpgt_epi32(_mm256_set1_epi32(left), lane), v);
  }
};
#undef DLSD_AVX2

namespace avx512 {
#define DLSD_ISA Avx512Ops
#define DLSD_ISA_TARGET "avx512f"
#include "conv_direct_tile.inc"
#undef DLSD_ISA
#undef DLSD_ISA_TARGET
}  // namespace avx512

namespace avx2 {
#define DLSD_ISA Avx2Ops
#define DLSD_ISA_TARGET "avx2,fma"
#include "conv_direct_tile.inc"
#undef DLSD_ISA
#undef DLSD_ISA_TARGET
}  // namespace avx2

using TileFn = void (*)(const float*, const Geometry&, const float*, const float*, int, int, float*,
                        std::size_t, int, const Epilogue&);

// Packs the weights as [cob][ci][9][CB] (zero for channels past cout) followed by the bias padded
// to ncob * CB.
void pack_weights(const float* w, const float* bias, int cin, int cout, int cb_size,
                  std::vector<float>& out) {
  const int ncob = (cout + cb_size - 1) / cb_size;
  const std::size_t nw = std::size_t(ncob) * cin * 9 * cb_size;
  out.assign(nw + std::size_t(ncob) * cb_size, 0.f);
  for (int co = 0; co < cout; ++co) {
    const int cb = co / cb_size, cc = co % cb_size;
    if (bias) out[nw + std::size_t(co)] = bias[co];
    for (int ci = 0; ci < cin; ++ci)
      for (int t = 0; t < 9; ++t)
        out[((std::size_t(cb) * cin + ci) * 9 + t) * cb_size + cc] = w[(std::size_t(co) * cin + ci) * 9 + t];
  }
}

// One convolution with the tile `fn` of NV vectors of L pixels x CB channels.
void run(TileFn fn, int L, int NV, int CB, const float* x, Shape xs, const float* w, const float* bias,
         int cout, float* y, const Epilogue& ep, Workspace& ws) {
  const int span = L * NV;
  const int wp = (xs.w + span - 1) / span * span + L;  // loads reach x0 + span + 2 at most
  const Geometry g{xs.c, xs.h, xs.w, wp, std::size_t(xs.c) * std::size_t(wp)};
  const int ncob = (cout + CB - 1) / CB;
  bool fresh = false;
  std::vector<float>& packed = prepared_weights(ws, w, bias, CB, fresh);
  if (fresh) pack_weights(w, bias, xs.c, cout, CB, packed);
  const float* bpk = packed.data() + std::size_t(ncob) * xs.c * 9 * CB;
  // The padded copy covers a band of output rows at a time (~4 MB), not the whole input: a copy
  // of the largest input (96 channels at full size) would add ~400 bytes per pixel of memory.
  const int band = std::clamp(int((std::size_t(4) << 20) / (g.row_stride * sizeof(float))) - 2, 4, xs.h);
  const std::size_t hw = xs.plane();
  // Loop order, from perf and bench_cpu_conv on a Zen 2 EPYC (512 KB of L2 per core):
  // - a group of channel blocks whose packed weights fit ~128 KB runs over each span while the
  //   span's 3 x Cin input lines are in L1/L2 (all weights per span streamed the deep layers'
  //   2.4 MB from L3);
  // - a column chunk of the row keeps the 3 x Cin input lines of an output row within ~160 KB, so
  //   the next output row of the chunk finds 2 of its 3 lines in L2. Without it a row of a wide
  //   deep layer (256 channels x 192 px: 0.6 MB) left L2 before the next row: 82 -> 50 GFLOP/s
  //   from 64 to 192 px wide, and every image above ~1000 px paid it.
  // The order changes no sum: a tile computes its pixels' full sums in one call.
  const std::size_t per_cb = std::size_t(xs.c) * 9 * CB * sizeof(float);
  const int group = int(std::clamp<std::size_t>((std::size_t(128) << 10) / per_cb, 1, std::size_t(ncob)));
  const std::size_t lines_per_span = std::size_t(3) * xs.c * span * sizeof(float);
  const int chunk = span * int(std::clamp<std::size_t>((std::size_t(160) << 10) / lines_per_span, 1,
                                                       std::size_t((xs.w + span - 1) / span)));
  const std::size_t cost = std::size_t(xs.c) * 9 * std::size_t(ncob) * CB * std::size_t(wp);
  // The output window (Workspace::window): rows as asked, columns from the span grid's start at
  // or before it, so loads stay within the padded row of wp floats.
  const auto& win = ws.window;
  const bool all = win.x1 <= 0;
  const int wy0 = all ? 0 : std::clamp(win.y0, 0, xs.h), wy1 = all ? xs.h : std::clamp(win.y1, wy0, xs.h);
  const int wx0 = all ? 0 : std::clamp(win.x0, 0, xs.w) / span * span;
  const int wx1 = all ? xs.w : std::clamp(win.x1, wx0, xs.w);
  float* xp = ws.xpad.reserve(std::size_t(band + 2) * g.row_stride * sizeof(float));
  for (int n = 0; n < xs.n; ++n) {
    const float* xn = x + std::size_t(n) * xs.c * hw;
    float* yn = y + std::size_t(n) * cout * hw;
    for (int r0 = wy0; r0 < wy1; r0 += band) {
      const int rows = std::min(band, wy1 - r0);
      pad_rows(xn, xs.c, xs.h, xs.w, r0, rows, xp, wp, ws.threads);
      parallel_for(ws.threads, std::size_t(rows), cost, [&](std::size_t b, std::size_t e) {
        for (int c0 = wx0; c0 < wx1; c0 += chunk)
          for (int cb0 = 0; cb0 < ncob; cb0 += group)
            for (std::size_t i = b; i < e; ++i) {
              const std::size_t r = std::size_t(r0) + i;
              for (int x0 = c0; x0 < std::min(wx1, c0 + chunk); x0 += span)
                for (int cb = cb0; cb < std::min(ncob, cb0 + group); ++cb) {
                  const int co0 = cb * CB, ncb = std::min(CB, cout - co0);
                  const float* wk = packed.data() + std::size_t(cb) * xs.c * 9 * CB;
                  fn(xp + i * g.row_stride + x0, g, wk, bpk + std::size_t(co0), co0, ncb,
                     yn + std::size_t(co0) * hw + r * xs.w + x0, hw, x0, ep);
                }
            }
      });
    }
  }
}

struct TileChoice {
  TileFn fn;
  int nv, cb;
};

}  // namespace

std::vector<float>& prepared_weights(Workspace& ws, const float* w, const float* bias, int layout,
                                     bool& fresh) {
  fresh = true;
  if (!ws.keep_prepared) {  // one scratch entry that no lookup matches, remade by every call
    ws.prepared.resize(1);
    ws.prepared.front().w = nullptr;
    return ws.prepared.front().data;
  }
  for (auto& p : ws.prepared)
    if (p.w == w && p.bias == bias && p.layout == layout) {
      fresh = false;
      return p.data;
    }
  ws.prepared.push_back({w, bias, layout, {}});
  return ws.prepared.back().data;
}

void conv3x3_direct(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                    const Epilogue& ep, Workspace& ws, Isa isa) {
  // Tile shapes that fill the accumulator registers; pick the one with the least padded work.
  // Ties go to the earlier entry.
  static const TileChoice k512[] = {{avx512::tile<2, 12>, 2, 12},
                                    {avx512::tile<3, 8>, 3, 8},
                                    {avx512::tile<4, 6>, 4, 6},
                                    {avx512::tile<1, 24>, 1, 24}};
  static const TileChoice k256[] = {
      {avx2::tile<2, 6>, 2, 6}, {avx2::tile<3, 4>, 3, 4}, {avx2::tile<1, 12>, 1, 12}};
  const bool wide = isa == Isa::avx512;
  const int L = wide ? 16 : 8;
  const TileChoice* first = wide ? std::begin(k512) : std::begin(k256);
  const TileChoice* last = wide ? std::end(k512) : std::end(k256);
  auto waste = [&](const TileChoice& t) {
    const long px = (xs.w + L * t.nv - 1) / (L * t.nv) * (L * t.nv);
    const long co = (cout + t.cb - 1) / t.cb * t.cb;
    return px * co;
  };
  const TileChoice* best = first;
  for (const TileChoice* t = first; t != last; ++t)
    if (waste(*t) < waste(*best)) best = t;
  run(best->fn, L, best->nv, best->cb, x, xs, w, bias, cout, y, ep, ws);
}

}  // namespace dlsd::cpu::detail
