// Winograd F(4x4, 3x3) convolution (Lavin & Gray 2016), NCHW, AVX-512. Per chunk of kTC = 48
// output tiles of 4x4 pixels (one tile per vector lane, three vectors): the 6x6 input patches are
// read from the image (masked contiguous loads + de-interleave for runs of 16 tiles in one row,
// masked gathers otherwise) and transformed (V = B^T d B), then 36 independent products
// M_t[co][tile] = sum_ci U_t[co][ci] V_t[ci][tile] run in register tiles (8 output channels x 48
// tiles), and the output transform Y = A^T M A with the fused epilogue stores 4x4 pixels per
// lane. U = G g G^T is computed once per call. (F(6x6, 3x3) measured slower in every layer here and
// was removed, docs/cpu.md.)

// GCC 12 flags the intentionally undefined lanes inside avx512fintrin.h (a known false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <cblas.h>
#include <immintrin.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "conv_direct.hpp"
#include "dlsd/parallel.hpp"

namespace dlsd::cpu::detail {

namespace {

// Register tile of the products: kCB output channels x kNV vectors of 16 tiles (24 accumulators).
// 8 x 3 rather than 12 x 2: no padded channels for the 64-wide layers (72 computed for 64 with
// 12) and 11 loads per 24 FMAs instead of 14 (measured, docs/cpu.md).
constexpr int kNV = 3, kCB = 8, kTC = 16 * kNV;

#define DLSD_AVX512 __attribute__((target("avx512f"), always_inline)) inline

// o = B^T d for the 6 points (0, 1, -1, 2, -2, inf).
DLSD_AVX512 void bt6(const __m512 d[6], __m512 o[6]) {
  const __m512 c4 = _mm512_set1_ps(4.f), c5 = _mm512_set1_ps(5.f), c2 = _mm512_set1_ps(2.f);
  const __m512 t0 = _mm512_fnmadd_ps(c5, d[2], _mm512_fmadd_ps(c4, d[0], d[4]));  // 4d0 - 5d2 + d4
  const __m512 a = _mm512_fnmadd_ps(c4, d[2], d[4]);                              // d4 - 4d2
  const __m512 b = _mm512_fnmadd_ps(c4, d[1], d[3]);                              // d3 - 4d1
  const __m512 c = _mm512_sub_ps(d[4], d[2]);                                     // d4 - d2
  const __m512 e = _mm512_mul_ps(c2, _mm512_sub_ps(d[3], d[1]));                  // 2(d3 - d1)
  o[0] = t0;
  o[1] = _mm512_add_ps(a, b);                                          // -4d1 - 4d2 + d3 + d4
  o[2] = _mm512_sub_ps(a, b);                                          // 4d1 - 4d2 - d3 + d4
  o[3] = _mm512_add_ps(c, e);                                          // -2d1 - d2 + 2d3 + d4
  o[4] = _mm512_sub_ps(c, e);                                          // 2d1 - d2 - 2d3 + d4
  o[5] = _mm512_fnmadd_ps(c5, d[3], _mm512_fmadd_ps(c4, d[1], d[5]));  // 4d1 - 5d3 + d5
}

// o = A^T m (4 outputs from 6).
DLSD_AVX512 void at6(const __m512 m[6], __m512 o[4]) {
  const __m512 s12 = _mm512_add_ps(m[1], m[2]), d12 = _mm512_sub_ps(m[1], m[2]);
  const __m512 s34 = _mm512_add_ps(m[3], m[4]), d34 = _mm512_sub_ps(m[3], m[4]);
  o[0] = _mm512_add_ps(_mm512_add_ps(m[0], s12), s34);
  o[1] = _mm512_fmadd_ps(_mm512_set1_ps(2.f), d34, d12);
  o[2] = _mm512_fmadd_ps(_mm512_set1_ps(4.f), s34, s12);
  o[3] = _mm512_add_ps(_mm512_fmadd_ps(_mm512_set1_ps(8.f), d34, d12), m[5]);
}

struct Plan {
  int cin, cout, h, w, ty, tx, ncob;
  std::size_t tiles;
};

// The 4x4 output tiles of a 3x3 convolution of input xs to cout channels, in blocks of kCB.
Plan make_plan(Shape xs, int cout) {
  Plan P{};
  P.cin = xs.c;
  P.cout = cout;
  P.h = xs.h;
  P.w = xs.w;
  P.ty = (xs.h + 3) / 4;
  P.tx = (xs.w + 3) / 4;
  P.ncob = (cout + kCB - 1) / kCB;
  P.tiles = std::size_t(P.ty) * P.tx;
  return P;
}

// Floats per Winograd-domain matrix t in the V / M / D buffers: rows x ld plus one cache line,
// so that the 36 stores (loads) of one tile's transform do not all fall into the same L1 set
// (rows x ld x 4 bytes is a multiple of 4 KB for 32 or 64 channels: 12-way set conflicts).
inline std::size_t tstride(int rows, int ld) {
  return std::size_t(rows) * std::size_t(ld) + 16;
}

// Lane data of one vector of tiles: input offsets, output offsets, validity.
struct Lanes {
  __m512i oy, ox;
  __mmask16 valid;
  // All 16 tiles consecutive in one tile row and fully inside the image: the output can be
  // written with contiguous stores (tile origin of lane 0 at row oy0, column ox0).
  bool row_run;
  int oy0, ox0;
};

__attribute__((target("avx512f"))) Lanes lanes(const Plan& P, std::size_t t0) {
  alignas(64) int oy[16], ox[16];
  __mmask16 valid = 0;
  for (int l = 0; l < 16; ++l) {
    const std::size_t t = t0 + std::size_t(l);
    if (t < P.tiles) {
      const int ty = int(t / std::size_t(P.tx)), tx = int(t % std::size_t(P.tx));
      oy[l] = 4 * ty;
      ox[l] = 4 * tx;
      valid = __mmask16(valid | (1u << l));
    } else {
      oy[l] = ox[l] = 0;
    }
  }
  const bool run =
      valid == 0xFFFF && oy[0] == oy[15] && ox[15] == ox[0] + 60 && oy[0] + 4 <= P.h && ox[0] + 64 <= P.w;
  return {_mm512_load_si512(oy), _mm512_load_si512(ox), valid, run, oy[0], ox[0]};
}

// V[t][ci][16 g + lane] for one vector of tiles; `ld` = floats per V row (tiles per chunk).
// o[j][l] = p[4 l + j] for l < 16, j < 4 (64 consecutive floats; `m` masks each of the four
// 16-float loads the same way, lanes off read as 0): two 2-vector permutes and a lane shuffle.
DLSD_AVX512 void deinterleave4(const float* p, __mmask16 m0, __m512 o[4], __mmask16 m1 = 0xFFFF,
                               __mmask16 m2 = 0xFFFF, __mmask16 m3 = 0xFFFF) {
  const __m512 r0 = _mm512_maskz_loadu_ps(m0, p), r1 = _mm512_maskz_loadu_ps(m1, p + 16);
  const __m512 r2 = _mm512_maskz_loadu_ps(m2, p + 32), r3 = _mm512_maskz_loadu_ps(m3, p + 48);
  for (int j = 0; j < 4; ++j) {
    const __m512i idx = _mm512_add_epi32(
        _mm512_set_epi32(0, 0, 0, 0, 0, 0, 0, 0, 28, 24, 20, 16, 12, 8, 4, 0), _mm512_set1_epi32(j));
    const __m512 lo = _mm512_permutex2var_ps(r0, idx, r1), hi = _mm512_permutex2var_ps(r2, idx, r3);
    o[j] = _mm512_shuffle_f32x4(lo, hi, 0x44);
  }
}

// Gather indices and masks of one vector of tiles that is not a row run.
struct GatherPlan {
  alignas(64) int idx[36][16];
  __mmask16 ok[36];
};

__attribute__((target("avx512f"))) void gather_plan(const Plan& P, const Lanes& L, GatherPlan& G) {
  const __m512i zero_i = _mm512_setzero_si512(), h = _mm512_set1_epi32(P.h), w = _mm512_set1_epi32(P.w);
  for (int i = 0; i < 6; ++i) {
    const __m512i iy = _mm512_add_epi32(L.oy, _mm512_set1_epi32(i - 1));
    const __mmask16 row_ok =
        __mmask16(L.valid & _mm512_cmpge_epi32_mask(iy, zero_i) & _mm512_cmplt_epi32_mask(iy, h));
    for (int j = 0; j < 6; ++j) {
      const __m512i ix = _mm512_add_epi32(L.ox, _mm512_set1_epi32(j - 1));
      G.ok[i * 6 + j] =
          __mmask16(row_ok & _mm512_cmpge_epi32_mask(ix, zero_i) & _mm512_cmplt_epi32_mask(ix, w));
      _mm512_store_si512(G.idx[i * 6 + j], _mm512_add_epi32(_mm512_mullo_epi32(iy, w), ix));
    }
  }
}

// V[t][ci][16 g + lane] of channel plane `base` for one vector of tiles, read straight from the
// unpadded image (no padded copy); `ld` = floats per V row, `vs` = floats per t.
__attribute__((target("avx512f"))) void transform_tiles(const Plan& P, const float* base, const Lanes& L,
                                                        const GatherPlan* G, float* v, std::size_t vs) {
  const __m512 zero = _mm512_setzero_ps();
  __m512 d[6][6];
  if (L.row_run) {
    // Run of 16 same-row tiles: each patch row is 66 consecutive pixels from ox0 - 1, read with
    // masked contiguous loads (the mask is the left zero padding) and de-interleaved. Patch
    // columns 4 and 5 are columns 0 and 1 of the next tile: the same vectors shifted by one lane,
    // with pixels 64 and 65 appended (ox0 + 63 is inside the run, ox0 + 64 may be past the edge).
    // That saves a second de-interleave (measured: the permutes bound this loop).
    const __mmask16 first = L.ox0 == 0 ? __mmask16(0xFFFE) : __mmask16(0xFFFF);
    const bool right = L.ox0 + 64 < P.w;
    for (int i = 0; i < 6; ++i) {
      const int yy = L.oy0 + i - 1;
      if (yy < 0 || yy >= P.h) {
        for (int j = 0; j < 6; ++j) d[i][j] = zero;
        continue;
      }
      const float* p = base + std::ptrdiff_t(yy) * P.w + L.ox0 - 1;
      deinterleave4(p, first, d[i]);
      const __m512i e4 = _mm512_castps_si512(_mm512_set1_ps(p[64]));
      const __m512i e5 = _mm512_castps_si512(right ? _mm512_set1_ps(p[65]) : zero);
      d[i][4] = _mm512_castsi512_ps(_mm512_alignr_epi32(e4, _mm512_castps_si512(d[i][0]), 1));
      d[i][5] = _mm512_castsi512_ps(_mm512_alignr_epi32(e5, _mm512_castps_si512(d[i][1]), 1));
    }
  } else {
    for (int i = 0; i < 6; ++i)
      for (int j = 0; j < 6; ++j)
        d[i][j] =
            _mm512_mask_i32gather_ps(zero, G->ok[i * 6 + j], _mm512_load_si512(G->idx[i * 6 + j]), base, 4);
  }
  __m512 tmp[6][6];
  for (int j = 0; j < 6; ++j) {
    const __m512 col[6] = {d[0][j], d[1][j], d[2][j], d[3][j], d[4][j], d[5][j]};
    __m512 o[6];
    bt6(col, o);
    for (int i = 0; i < 6; ++i) tmp[i][j] = o[i];
  }
  for (int i = 0; i < 6; ++i) {
    __m512 o[6];
    bt6(tmp[i], o);
    for (int j = 0; j < 6; ++j) _mm512_store_ps(v + std::size_t(i * 6 + j) * vs, o[j]);
  }
}

constexpr int kMaxVec = 8;  // vectors per call of input_transform (the weight gradient's 128 tiles)
static_assert(kNV <= kMaxVec);

// V[t][ci][16 g + lane] for the vectors of tiles L[0..nv) (g = 0..nv-1); `ld` = floats per V row.
// Channel-major: the nv vectors of a chunk read adjacent pixels of the same rows, and the rows
// of the next channel are prefetched meanwhile (cin x 6 short row streams are more than the
// hardware prefetcher follows; measured: these loads were the hot spot, missing to memory).
__attribute__((target("avx512f"))) void input_transform(const Plan& P, const float* x, const Lanes* L, int nv,
                                                        float* V, int ld) {
  GatherPlan G[kMaxVec];
  for (int g = 0; g < nv; ++g)
    if (!L[g].row_run && L[g].valid) gather_plan(P, L[g], G[g]);
  const std::size_t hw = std::size_t(P.h) * std::size_t(P.w), vs = tstride(P.cin, ld);
  for (int ci = 0; ci < P.cin; ++ci) {
    const float* base = x + std::size_t(ci) * hw;
    if (ci + 1 < P.cin)
      for (int g = 0; g < nv; ++g) {
        if (!L[g].row_run) continue;
        for (int i = 0; i < 6; ++i) {
          const int yy = L[g].oy0 + i - 1;
          if (yy < 0 || yy >= P.h) continue;
          const float* p = base + hw + std::ptrdiff_t(yy) * P.w + L[g].ox0 - 1;
          for (int k = 0; k < 5; ++k) _mm_prefetch(reinterpret_cast<const char*>(p + 16 * k), _MM_HINT_T0);
        }
      }
    for (int g = 0; g < nv; ++g)
      if (L[g].valid)
        transform_tiles(P, base, L[g], &G[g], V + std::size_t(ci) * std::size_t(ld) + 16 * std::size_t(g),
                        vs);
  }
}

// Floats per t of the per-block product buffer Mb[t][c][kTC] (+ one line: see tstride).
constexpr std::size_t kMbStride = std::size_t(kCB) * kTC + 16;

// M[t][c][tile] = sum_ci U_t[cb kCB + c][ci] V_t[ci][tile] for t in [t0, t1) and the kCB
// output channels of block cb; `ms` = floats per t of M.
__attribute__((target("avx512f"))) void products(const Plan& P, const float* U, const float* V, int cb,
                                                 int t0, int t1, float* M, std::size_t ms) {
  for (int t = t0; t < t1; ++t) {
    __m512 acc[kCB][kNV];
#pragma GCC unroll 12
    for (int c = 0; c < kCB; ++c)
      for (int v = 0; v < kNV; ++v) acc[c][v] = _mm512_setzero_ps();
    const float* vt = V + std::size_t(t) * tstride(P.cin, kTC);
    const float* ut = U + (std::size_t(t) * P.ncob + std::size_t(cb)) * std::size_t(P.cin) * kCB;
    for (int ci = 0; ci < P.cin; ++ci) {
      __m512 v[kNV];
      for (int k = 0; k < kNV; ++k) v[k] = _mm512_load_ps(vt + std::size_t(ci) * kTC + 16 * std::size_t(k));
      const float* u = ut + std::size_t(ci) * kCB;
#pragma GCC unroll 12
      for (int c = 0; c < kCB; ++c) {
        const __m512 b = _mm512_set1_ps(u[c]);
        for (int k = 0; k < kNV; ++k) acc[c][k] = _mm512_fmadd_ps(v[k], b, acc[c][k]);
      }
    }
#pragma GCC unroll 12
    for (int c = 0; c < kCB; ++c) {
      float* m = M + std::size_t(t) * ms + std::size_t(c) * kTC;
      for (int k = 0; k < kNV; ++k) _mm512_store_ps(m + 16 * k, acc[c][k]);
    }
  }
}

// Y = A^T M A + epilogue of output channel co for one vector of tiles; mc = the channel's row
// of products for this vector, `ms` floats per t; yc = the channel's output plane.
__attribute__((target("avx512f"))) void store_tiles(const Plan& P, const float* mc, std::size_t ms, int co,
                                                    const Lanes& L, const float* bias, const Epilogue& ep,
                                                    float* yc) {
  const __m512 zero = _mm512_setzero_ps();
  __m512 tmp[4][6];
  for (int j = 0; j < 6; ++j) {
    __m512 col[6];
    for (int i = 0; i < 6; ++i) col[i] = _mm512_load_ps(mc + std::size_t(i * 6 + j) * ms);
    __m512 o[4];
    at6(col, o);
    for (int i = 0; i < 4; ++i) tmp[i][j] = o[i];
  }
  const __m512 b = _mm512_set1_ps(bias ? bias[co] : 0.f);
  const __m512 sc = _mm512_set1_ps(ep.scale ? ep.scale[co] : 1.f);
  const __m512 sh = _mm512_set1_ps(ep.shift ? ep.shift[co] : 0.f);
  for (int i = 0; i < 4; ++i) {
    __m512 o[4];
    at6(tmp[i], o);
    for (int j = 0; j < 4; ++j) {
      o[j] = _mm512_add_ps(o[j], b);
      if (ep.relu) o[j] = _mm512_max_ps(o[j], zero);
      if (ep.scale) o[j] = _mm512_fmadd_ps(o[j], sc, sh);
    }
    if (L.row_run) {
      // Row i of 16 tiles = 64 contiguous pixels, pixel 4l + j = o[j][l]: a 4 x 16 transpose
      // (unpack, in-lane shuffle, then 128-bit lane shuffles) and 4 stores.
      const __m512 t0 = _mm512_unpacklo_ps(o[0], o[1]), t1 = _mm512_unpackhi_ps(o[0], o[1]);
      const __m512 t2 = _mm512_unpacklo_ps(o[2], o[3]), t3 = _mm512_unpackhi_ps(o[2], o[3]);
      const __m512 u0 = _mm512_shuffle_ps(t0, t2, 0x44), u1 = _mm512_shuffle_ps(t0, t2, 0xEE);
      const __m512 u2 = _mm512_shuffle_ps(t1, t3, 0x44), u3 = _mm512_shuffle_ps(t1, t3, 0xEE);
      const __m512 v0 = _mm512_shuffle_f32x4(u0, u1, 0x44), v1 = _mm512_shuffle_f32x4(u2, u3, 0x44);
      const __m512 v2 = _mm512_shuffle_f32x4(u0, u1, 0xEE), v3 = _mm512_shuffle_f32x4(u2, u3, 0xEE);
      float* row = yc + std::size_t(L.oy0 + i) * std::size_t(P.w) + std::size_t(L.ox0);
      _mm512_storeu_ps(row, _mm512_shuffle_f32x4(v0, v1, 0x88));
      _mm512_storeu_ps(row + 16, _mm512_shuffle_f32x4(v0, v1, 0xDD));
      _mm512_storeu_ps(row + 32, _mm512_shuffle_f32x4(v2, v3, 0x88));
      _mm512_storeu_ps(row + 48, _mm512_shuffle_f32x4(v2, v3, 0xDD));
      continue;
    }
    const __m512i out_base = _mm512_add_epi32(_mm512_mullo_epi32(L.oy, _mm512_set1_epi32(P.w)), L.ox);
    const __mmask16 row_ok =
        _mm512_cmplt_epi32_mask(_mm512_add_epi32(L.oy, _mm512_set1_epi32(i)), _mm512_set1_epi32(P.h));
    for (int j = 0; j < 4; ++j) {
      const __mmask16 col_ok =
          _mm512_cmplt_epi32_mask(_mm512_add_epi32(L.ox, _mm512_set1_epi32(j)), _mm512_set1_epi32(P.w));
      const __mmask16 m = __mmask16(L.valid & row_ok & col_ok);
      const __m512i idx = _mm512_add_epi32(out_base, _mm512_set1_epi32(i * P.w + j));
      _mm512_mask_i32scatter_ps(yc, m, idx, o[j], 4);
    }
  }
}

// Output transform of channels [co0, co1) for the vectors L[0..nv); M points at channel co0's
// row of products, `ms` floats per t. Channel-major like the input: the nv vectors write
// adjacent pixels of the same rows while the next channel's lines are fetched for ownership
// (the stores to cout x 4 rows stalled on their read-for-ownership misses).
__attribute__((target("avx512f"))) void output_transform(const Plan& P, const float* M, std::size_t ms,
                                                         int co0, int co1, const Lanes* L, int nv,
                                                         const float* bias, const Epilogue& ep, float* y) {
  const std::size_t hw = std::size_t(P.h) * P.w;
  for (int co = co0; co < co1; ++co) {
    float* yc = y + std::size_t(co) * hw;
    if (co + 1 < co1)
      for (int g = 0; g < nv; ++g) {
        if (!L[g].row_run) continue;
        for (int i = 0; i < 4; ++i) {
          const float* row = yc + hw + std::size_t(L[g].oy0 + i) * std::size_t(P.w) + std::size_t(L[g].ox0);
          for (int k = 0; k < 4; ++k) _mm_prefetch(reinterpret_cast<const char*>(row + 16 * k), _MM_HINT_ET0);
        }
      }
    for (int g = 0; g < nv; ++g)
      if (L[g].valid)
        store_tiles(P, M + std::size_t(co - co0) * kTC + std::size_t(16 * g), ms, co, L[g], bias, ep, yc);
  }
}

// u = G g for 3 values (points 0, 1, -1, 2, -2, inf).
inline void g6(float g0, float g1, float g2, float u[6]) {
  const float a = g0 + g2, b = g0 / 24.f + g2 / 6.f;
  u[0] = g0 / 4.f;
  u[1] = -(a + g1) / 6.f;
  u[2] = -(a - g1) / 6.f;
  u[3] = b + g1 / 12.f;
  u[4] = b - g1 / 12.f;
  u[5] = g2;
}

// o = G g for 3 kernel values, 8 output channels per lane (points 0, 1, -1, 2, -2, inf).
__attribute__((target("avx512f"), always_inline)) inline void g6v(__m256 g0, __m256 g1, __m256 g2,
                                                                  __m256 o[6]) {
  const __m256 a = _mm256_add_ps(g0, g2);
  const __m256 b =
      _mm256_add_ps(_mm256_mul_ps(g0, _mm256_set1_ps(1.f / 24)), _mm256_mul_ps(g2, _mm256_set1_ps(1.f / 6)));
  const __m256 c = _mm256_mul_ps(g1, _mm256_set1_ps(1.f / 12)), m6 = _mm256_set1_ps(-1.f / 6);
  o[0] = _mm256_mul_ps(g0, _mm256_set1_ps(0.25f));
  o[1] = _mm256_mul_ps(_mm256_add_ps(a, g1), m6);
  o[2] = _mm256_mul_ps(_mm256_sub_ps(a, g1), m6);
  o[3] = _mm256_add_ps(b, c);
  o[4] = _mm256_sub_ps(b, c);
  o[5] = g2;
}

// U[t][cob][ci][CB] = (G g G^T)[t] for each (co, ci), zero for padded channels. Runs on every
// call (weights change every training step), so it is kept cheap: the kCB = 8 channels of a
// block are the 8 lanes of the two separable passes and of one store per t (a scalar version
// with a zero-filled U took a fifth of the time of the 512-channel layers, measured). Every
// float of U is written, so U is only resized.
static_assert(kCB == 8, "transform_weights: one __m256 lane per channel of a block");
__attribute__((target("avx512f"))) void transform_block(const Plan& P, const float* w, std::size_t cb,
                                                        float* u) {
  const std::size_t tstep = std::size_t(P.ncob) * std::size_t(P.cin) * kCB;  // floats per t
  for (int ci = 0; ci < P.cin; ++ci) {
    alignas(32) float g[9][kCB];  // tap x channel of the block
    for (int cc = 0; cc < kCB; ++cc) {
      const std::size_t co = cb * kCB + std::size_t(cc);
      const float* src = w + (co * std::size_t(P.cin) + std::size_t(ci)) * 9;
      for (int k = 0; k < 9; ++k) g[k][cc] = co < std::size_t(P.cout) ? src[k] : 0.f;
    }
    __m256 col[3][6];  // G applied to each kernel column
    for (int k = 0; k < 3; ++k)
      g6v(_mm256_load_ps(g[k]), _mm256_load_ps(g[3 + k]), _mm256_load_ps(g[6 + k]), col[k]);
    float* dst = u + (cb * std::size_t(P.cin) + std::size_t(ci)) * kCB;
    for (int i = 0; i < 6; ++i) {
      __m256 row[6];
      g6v(col[0][i], col[1][i], col[2][i], row);
      for (int j = 0; j < 6; ++j) _mm256_storeu_ps(dst + std::size_t(i * 6 + j) * tstep, row[j]);
    }
  }
}

void transform_weights(const Plan& P, const float* w, std::vector<float>& U, int threads) {
  U.resize(std::size_t(36) * P.ncob * P.cin * kCB);
  float* u = U.data();
  parallel_for(threads, std::size_t(P.ncob), std::size_t(P.cin) * kCB * 60,
               [&](std::size_t b, std::size_t e) {
                 for (std::size_t cb = b; cb < e; ++cb) transform_block(P, w, cb, u);
               });
}

}  // namespace

void conv3x3_winograd(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                      const Epilogue& ep, Workspace& ws) {
  const Plan P = make_plan(xs, cout);
  bool fresh = false;
  std::vector<float>& prepared = prepared_weights(ws, w, nullptr, kPreparedWinograd, fresh);
  if (fresh) transform_weights(P, w, prepared, ws.threads);
  const std::size_t hw = xs.plane();
  const std::size_t chunks = (P.tiles + kTC - 1) / kTC;
  // Loop order (measured, docs/cpu.md): with few input channels V (36 x cin x kTC floats) stays
  // in L2 while each block of kCB output channels runs its 36 products and, at once, its output
  // transform ("fused": the products of a block stay in L1). With many input channels V does not
  // fit, so each t runs all channel blocks while V_t is hot and the output transform reads the
  // products of all channels afterwards.
  const bool fused = P.cin <= 128;
  const std::size_t ms = fused ? kMbStride : tstride(P.ncob * kCB, kTC);
  const std::size_t vsize = 36 * tstride(P.cin, kTC), msize = 36 * ms;
  const float* U = prepared.data();
  if (ws.col.size() < std::size_t(ws.threads)) ws.col.resize(std::size_t(ws.threads));
  if (ws.dw_part.size() < std::size_t(ws.threads)) ws.dw_part.resize(std::size_t(ws.threads));
  for (int t = 0; t < ws.threads; ++t) {
    // +16 floats so the buffers can be 64-byte aligned.
    if (ws.col[std::size_t(t)].size() < vsize + 16) ws.col[std::size_t(t)].resize(vsize + 16);
    if (ws.dw_part[std::size_t(t)].size() < msize + 16) ws.dw_part[std::size_t(t)].resize(msize + 16);
  }
  auto aligned = [](std::vector<float>& v) {
    auto p = reinterpret_cast<std::uintptr_t>(v.data());
    return reinterpret_cast<float*>((p + 63) & ~std::uintptr_t(63));
  };
  for (int n = 0; n < xs.n; ++n) {
    const float* xn = x + std::size_t(n) * xs.c * hw;
    float* yn = y + std::size_t(n) * cout * hw;
    parallel_for_t(ws.threads, chunks, vsize * std::size_t(cout), [&](std::size_t b, std::size_t e, int t) {
      float* V = aligned(ws.col[std::size_t(t)]);
      float* M = aligned(ws.dw_part[std::size_t(t)]);
      for (std::size_t c = b; c < e; ++c) {
        Lanes L[kNV];
        for (int g = 0; g < kNV; ++g) L[g] = lanes(P, c * kTC + 16 * std::size_t(g));
        input_transform(P, xn, L, kNV, V, kTC);
        if (fused) {
          for (int cb = 0; cb < P.ncob; ++cb) {
            products(P, U, V, cb, 0, 36, M, kMbStride);
            output_transform(P, M, kMbStride, cb * kCB, std::min(cout, (cb + 1) * kCB), L, kNV, bias, ep, yn);
          }
        } else {
          for (int tt = 0; tt < 36; ++tt)
            for (int cb = 0; cb < P.ncob; ++cb)
              products(P, U, V, cb, tt, tt + 1, M + std::size_t(cb) * kCB * kTC, ms);
          output_transform(P, M, ms, 0, cout, L, kNV, bias, ep, yn);
        }
      }
    });
  }
}

namespace {

constexpr int kDwChunk = 128;  // tiles per chunk of the weight gradient (the GEMMs' inner size)

// o = A d for the 4 values of one column of a 4x4 output-gradient tile (A = (A^T)^T, 6 x 4).
DLSD_AVX512 void a6(const __m512 d[4], __m512 o[6]) {
  const __m512 s02 = _mm512_add_ps(d[0], d[2]), s13 = _mm512_add_ps(d[1], d[3]);
  const __m512 c2 = _mm512_set1_ps(2.f), c4 = _mm512_set1_ps(4.f), c8 = _mm512_set1_ps(8.f);
  const __m512 p = _mm512_fmadd_ps(c4, d[2], d[0]), q = _mm512_fmadd_ps(c8, d[3], _mm512_mul_ps(c2, d[1]));
  o[0] = d[0];
  o[1] = _mm512_add_ps(s02, s13);
  o[2] = _mm512_sub_ps(s02, s13);
  o[3] = _mm512_add_ps(p, q);
  o[4] = _mm512_sub_ps(p, q);
  o[5] = d[3];
}

// D[t][co][16 g + lane] = (A dY A^T)[t] of one vector of tiles; pixels outside the image are 0.
__attribute__((target("avx512f"))) void grad_transform(const Plan& P, const float* dy, const Lanes& L, int g,
                                                       float* D, int ld) {
  const std::size_t hw = std::size_t(P.h) * P.w;
  const __m512i base = _mm512_add_epi32(_mm512_mullo_epi32(L.oy, _mm512_set1_epi32(P.w)), L.ox);
  __mmask16 ok[4][4];
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      ok[i][j] = __mmask16(
          L.valid &
          _mm512_cmplt_epi32_mask(_mm512_add_epi32(L.oy, _mm512_set1_epi32(i)), _mm512_set1_epi32(P.h)) &
          _mm512_cmplt_epi32_mask(_mm512_add_epi32(L.ox, _mm512_set1_epi32(j)), _mm512_set1_epi32(P.w)));
  for (int co = 0; co < P.cout; ++co) {
    const float* dc = dy + std::size_t(co) * hw;
    __m512 d[4][4];
    if (L.row_run) {
      for (int i = 0; i < 4; ++i)
        deinterleave4(dc + std::size_t(L.oy0 + i) * std::size_t(P.w) + std::size_t(L.ox0), 0xFFFF, d[i]);
    } else {
      for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
          d[i][j] = _mm512_mask_i32gather_ps(_mm512_setzero_ps(), ok[i][j],
                                             _mm512_add_epi32(base, _mm512_set1_epi32(i * P.w + j)), dc, 4);
    }
    __m512 tmp[6][4];
    for (int j = 0; j < 4; ++j) {
      const __m512 col[4] = {d[0][j], d[1][j], d[2][j], d[3][j]};
      __m512 o[6];
      a6(col, o);
      for (int i = 0; i < 6; ++i) tmp[i][j] = o[i];
    }
    for (int i = 0; i < 6; ++i) {
      __m512 o[6];
      a6(tmp[i], o);
      for (int j = 0; j < 6; ++j)
        _mm512_store_ps(D + std::size_t(i * 6 + j) * tstride(P.cout, ld) + std::size_t(co) * std::size_t(ld) +
                            16 * std::size_t(g),
                        o[j]);
    }
  }
}

float* aligned64(std::vector<float>& v, std::size_t n) {
  if (v.size() < n + 16) v.resize(n + 16);
  auto p = reinterpret_cast<std::uintptr_t>(v.data());
  return reinterpret_cast<float*>((p + 63) & ~std::uintptr_t(63));
}

}  // namespace

void conv3x3_winograd_dweight(const float* x, Shape xs, int cout, const float* dy, float* dw, Workspace& ws) {
  const Plan P = make_plan(xs, cout);
  const std::size_t hw = xs.plane();
  const std::size_t chunks = (P.tiles + kDwChunk - 1) / kDwChunk;
  const std::size_t vsize = 36 * tstride(P.cin, kDwChunk), dsize = 36 * tstride(P.cout, kDwChunk);
  const std::size_t usize = std::size_t(36) * P.cout * P.cin;
  const int nt = std::max(1, ws.threads);
  ws.col.resize(std::max(ws.col.size(), std::size_t(2 * nt)));
  ws.dw_part.resize(std::max(ws.dw_part.size(), std::size_t(nt)));
  for (int t = 0; t < nt; ++t) ws.dw_part[std::size_t(t)].assign(usize, 0.f);
  openblas_set_num_threads(1);
  for (int n = 0; n < xs.n; ++n) {
    const float* xn = x + std::size_t(n) * xs.c * hw;
    const float* dyn = dy + std::size_t(n) * cout * hw;
    parallel_for_t(nt, chunks, vsize * std::size_t(cout), [&](std::size_t b, std::size_t e, int t) {
      float* V = aligned64(ws.col[std::size_t(2 * t)], vsize);
      float* D = aligned64(ws.col[std::size_t(2 * t + 1)], dsize);
      float* dU = ws.dw_part[std::size_t(t)].data();
      for (std::size_t c = b; c < e; ++c) {
        const std::size_t t0 = c * kDwChunk;
        const int groups = int(std::min<std::size_t>(kDwChunk, P.tiles - t0) + 15) / 16;
        Lanes L[kDwChunk / 16];
        for (int g = 0; g < groups; ++g) {
          L[g] = lanes(P, t0 + std::size_t(16 * g));
          grad_transform(P, dyn, L[g], g, D, kDwChunk);
        }
        input_transform(P, xn, L, groups, V, kDwChunk);
        const int k = 16 * groups;
        // dU_t[co][ci] += sum over the chunk's tiles of D_t[co][tile] * V_t[ci][tile].
        for (int tt = 0; tt < 36; ++tt)
          cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, P.cout, P.cin, k, 1.f,
                      D + std::size_t(tt) * tstride(P.cout, kDwChunk), kDwChunk,
                      V + std::size_t(tt) * tstride(P.cin, kDwChunk), kDwChunk, 1.f,
                      dU + std::size_t(tt) * P.cout * P.cin, P.cin);
      }
    });
  }
  // dW[co][ci] += G^T dU G (3x3 from 6x6), summing the per-thread partials.
  static constexpr float G[6][3] = {{1.f / 4, 0, 0},
                                    {-1.f / 6, -1.f / 6, -1.f / 6},
                                    {-1.f / 6, 1.f / 6, -1.f / 6},
                                    {1.f / 24, 1.f / 12, 1.f / 6},
                                    {1.f / 24, -1.f / 12, 1.f / 6},
                                    {0, 0, 1}};
  parallel_for(nt, std::size_t(cout), std::size_t(P.cin) * 400, [&](std::size_t b, std::size_t e) {
    for (std::size_t co = b; co < e; ++co)
      for (int ci = 0; ci < P.cin; ++ci) {
        float u[6][6];
        for (int tt = 0; tt < 36; ++tt) {
          float s = 0.f;
          for (int t = 0; t < nt; ++t)
            s += ws.dw_part[std::size_t(t)][(std::size_t(tt) * P.cout + co) * P.cin + std::size_t(ci)];
          u[tt / 6][tt % 6] = s;
        }
        float* out = dw + (co * std::size_t(P.cin) + std::size_t(ci)) * 9;
        for (int a = 0; a < 3; ++a) {
          float r[6];  // (G^T u)[a][.]
          for (int j = 0; j < 6; ++j)
            r[j] = G[0][a] * u[0][j] + G[1][a] * u[1][j] + G[2][a] * u[2][j] + G[3][a] * u[3][j] +
                   G[4][a] * u[4][j] + G[5][a] * u[5][j];
          for (int bb = 0; bb < 3; ++bb)
            out[a * 3 + bb] += r[0] * G[0][bb] + r[1] * G[1][bb] + r[2] * G[2][bb] + r[3] * G[3][bb] +
                               r[4] * G[4][bb] + r[5] * G[5][bb];
        }
      }
  });
}

}  // namespace dlsd::cpu::detail
