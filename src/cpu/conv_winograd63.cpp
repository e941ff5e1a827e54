// Winograd F(6x6, 3x3) convolution (Lavin & Gray 2016; the interpolation points 0, +-1, +-2,
// +-1/2 and the B^T, G, A^T matrices of ncnn's winograd63), NCHW, AVX-512. It needs 64 products
// per 6x6 output tile (1.78 per pixel) where F(4x4, 3x3) needs 2.25, and reads 8 input rows per 6
// output rows (1.33 instead of 1.5).
//
// Tiles: th x tw tiles of 6x6 pixels, numbered row by row with one dummy tile after each tile row
// (q = k * (tw + 1) + i). In these "virtual rows" every tile's 8x8 patch starts 6 floats after its
// neighbour's, also across tile rows, so one vector of 16 consecutive tiles (one tile per lane)
// is read from one padded scratch row per patch row: the scratch is filled with masked loads
// from the image (zero padding, no gathers), then de-interleaved at stride 6 with permutes. The
// dummy tiles (1 in tw + 1 lanes) are computed and never stored. Per chunk of 32 tiles: V = B^T d B
// for every input channel, the 64 products M_t = U_t V_t in 12 x 32 register tiles, Y = A^T M A
// with the fused epilogue, interleaved back into a scratch row and stored with masked stores.
//
// GCC 12 flags the intentionally undefined lanes inside avx512fintrin.h (a known false positive).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include "conv_winograd63.hpp"

#include <immintrin.h>

#include <algorithm>
#include <array>
#include <cstdint>

#include "parallel.hpp"

namespace dlsd::cpu::detail {

namespace {

constexpr int kCB = 8, kTC = 32;  // register tile: 8 output channels x 32 tiles (2 vectors)
constexpr int kIn = 98;           // floats of one patch row of 16 tiles (6 * 15 + 8)
constexpr int kSW = 128;          // floats per scratch row (the de-interleave reads up to 103)
constexpr int kMaxSeg = 40;       // virtual-row segments of one vector (w >= 8: >= 18 floats each)

#define DLSD_AVX512 __attribute__((target("avx512f"), always_inline)) inline

// o = B^T x (8 points), 26 operations.
DLSD_AVX512 void bt8(const __m512 x[8], __m512 o[8]) {
  const __m512 c525 = _mm512_set1_ps(5.25f), c425 = _mm512_set1_ps(4.25f), c125 = _mm512_set1_ps(1.25f);
  const __m512 c25 = _mm512_set1_ps(2.5f), c4 = _mm512_set1_ps(4.f), c2 = _mm512_set1_ps(2.f);
  const __m512 c05 = _mm512_set1_ps(0.5f), c025 = _mm512_set1_ps(0.25f);
  o[0] = _mm512_fmadd_ps(c525, _mm512_sub_ps(x[4], x[2]), _mm512_sub_ps(x[0], x[6]));
  o[7] = _mm512_fmadd_ps(c525, _mm512_sub_ps(x[3], x[5]), _mm512_sub_ps(x[7], x[1]));
  const __m512 t1 = _mm512_fnmadd_ps(c425, x[4], _mm512_add_ps(x[2], x[6]));
  const __m512 t2 = _mm512_fnmadd_ps(c425, x[3], _mm512_add_ps(x[1], x[5]));
  o[1] = _mm512_add_ps(t1, t2);
  o[2] = _mm512_sub_ps(t1, t2);
  const __m512 t3 = _mm512_fnmadd_ps(c125, x[4], _mm512_fmadd_ps(c025, x[2], x[6]));
  const __m512 t4 = _mm512_fmadd_ps(c2, x[5], _mm512_fnmadd_ps(c25, x[3], _mm512_mul_ps(c05, x[1])));
  o[3] = _mm512_add_ps(t3, t4);
  o[4] = _mm512_sub_ps(t3, t4);
  const __m512 t5 = _mm512_fmadd_ps(c4, _mm512_fnmadd_ps(c125, x[4], x[2]), x[6]);
  const __m512 t6 = _mm512_fmadd_ps(c05, x[5], _mm512_fnmadd_ps(c25, x[3], _mm512_mul_ps(c2, x[1])));
  o[5] = _mm512_add_ps(t5, t6);
  o[6] = _mm512_sub_ps(t5, t6);
}

// o = A^T m (6 outputs from 8), 20 operations.
DLSD_AVX512 void at8(const __m512 m[8], __m512 o[6]) {
  const __m512 s12 = _mm512_add_ps(m[1], m[2]), d12 = _mm512_sub_ps(m[1], m[2]);
  const __m512 s34 = _mm512_add_ps(m[3], m[4]), d34 = _mm512_sub_ps(m[3], m[4]);
  const __m512 s56 = _mm512_add_ps(m[5], m[6]), d56 = _mm512_sub_ps(m[5], m[6]);
  const __m512 c2 = _mm512_set1_ps(2.f), c4 = _mm512_set1_ps(4.f), c8 = _mm512_set1_ps(8.f);
  const __m512 c16 = _mm512_set1_ps(16.f), c32 = _mm512_set1_ps(32.f);
  o[0] = _mm512_fmadd_ps(c32, s56, _mm512_add_ps(_mm512_add_ps(m[0], s12), s34));
  o[1] = _mm512_fmadd_ps(c16, d56, _mm512_fmadd_ps(c2, d34, d12));
  o[2] = _mm512_fmadd_ps(c8, s56, _mm512_fmadd_ps(c4, s34, s12));
  o[3] = _mm512_fmadd_ps(c4, d56, _mm512_fmadd_ps(c8, d34, d12));
  o[4] = _mm512_fmadd_ps(c2, s56, _mm512_fmadd_ps(c16, s34, s12));
  o[5] = _mm512_add_ps(_mm512_add_ps(_mm512_fmadd_ps(c32, d34, d12), d56), m[7]);
}

// Permute tables (compile-time constants). De-interleave: lane l of d[j] = s[6 l + j], taken from
// the windows s + j + {0, 32, 64} (lanes 0-5, 6-10, 11-15). Interleave: output vector v, lane m
// (pixel p = 16 v + m) = o[p % 6][p / 6], from the pairs (o0, o1), (o2, o3), (o4, o5).
struct Tables {
  alignas(64) int deint[3][16];
  alignas(64) int inter[6][3][16];
  __mmask16 inter_mask[6][3];
};

constexpr Tables make_tables() {
  Tables t{};
  for (int l = 0; l < 16; ++l) {
    const int g = l <= 5 ? 0 : l <= 10 ? 1 : 2;
    for (int k = 0; k < 3; ++k) t.deint[k][l] = k == g ? 6 * l - 32 * g : 0;
  }
  for (int v = 0; v < 6; ++v) {
    for (int k = 0; k < 3; ++k) t.inter_mask[v][k] = 0;
    for (int m = 0; m < 16; ++m) {
      const int p = 16 * v + m, jj = p % 6, pair = jj / 2;
      for (int k = 0; k < 3; ++k) t.inter[v][k][m] = k == pair ? p / 6 + 16 * (jj % 2) : 0;
      t.inter_mask[v][pair] = __mmask16(t.inter_mask[v][pair] | (1u << m));
    }
  }
  return t;
}

constexpr Tables kTables = make_tables();

DLSD_AVX512 void deinterleave6(const float* s, __m512 d[8]) {
  const __m512i ia = _mm512_load_si512(kTables.deint[0]), ib = _mm512_load_si512(kTables.deint[1]),
                ic = _mm512_load_si512(kTables.deint[2]);
  for (int j = 0; j < 8; ++j) {
    const float* p = s + j;
    __m512 r = _mm512_permutex2var_ps(_mm512_loadu_ps(p), ia, _mm512_loadu_ps(p + 16));
    r = _mm512_mask_mov_ps(r, 0x07C0,
                           _mm512_permutex2var_ps(_mm512_loadu_ps(p + 32), ib, _mm512_loadu_ps(p + 48)));
    d[j] = _mm512_mask_mov_ps(r, 0xF800,
                              _mm512_permutex2var_ps(_mm512_loadu_ps(p + 64), ic, _mm512_loadu_ps(p + 80)));
  }
}

DLSD_AVX512 __m512 interleave6(const __m512 o[6], int v) {
  const auto& T = kTables;
  __m512 r = _mm512_permutex2var_ps(o[0], _mm512_load_si512(T.inter[v][0]), o[1]);
  r = _mm512_mask_mov_ps(r, T.inter_mask[v][1],
                         _mm512_permutex2var_ps(o[2], _mm512_load_si512(T.inter[v][1]), o[3]));
  return _mm512_mask_mov_ps(r, T.inter_mask[v][2],
                            _mm512_permutex2var_ps(o[4], _mm512_load_si512(T.inter[v][2]), o[5]));
}

struct Plan {
  int cin, cout, h, w, th, tw, ncob;
  std::size_t tiles;  // virtual tiles: th * (tw + 1)
};

inline std::size_t tstride(int rows) {
  return std::size_t(rows) * kTC + 16;  // + one line: the 64 stores of a tile spread over L1 sets
}

// A run of scratch floats [u0, u1) that maps to tile row k, image column col0 + (u - u0).
struct Seg {
  int u0, u1, k, col0;
};

// Segments of the floats [6 q0, 6 q0 + len) of the virtual rows; `shift` = 1 for input patches
// (column -1 is the left zero padding), 0 for outputs.
int segments(const Plan& P, std::size_t q0, int len, int shift, Seg* out) {
  const std::size_t row = 6 * std::size_t(P.tw + 1);
  int n = 0;
  for (int u = 0; u < len && n < kMaxSeg;) {
    const std::size_t X = 6 * q0 + std::size_t(u);
    const int k = int(X / row), xr = int(X % row);
    const int l = std::min(len - u, int(row) - xr);
    out[n++] = {u, u + l, k, xr - shift};
    u += l;
  }
  return n;
}

DLSD_AVX512 __mmask16 range_mask(int lo, int hi) {  // lanes [lo, hi) of 16
  lo = std::clamp(lo, 0, 16);
  hi = std::clamp(hi, 0, 16);
  return hi <= lo ? __mmask16(0) : __mmask16(((1u << hi) - 1u) & ~((1u << lo) - 1u));
}

// dst[u] = row[col0 + u] for u < n where 0 <= col0 + u < w, else 0 (row null: all zero).
DLSD_AVX512 void fill_row(const float* row, int col0, int n, int w, float* dst) {
  for (int u = 0; u < n; u += 16) {
    const int c = col0 + u;
    const __mmask16 st = range_mask(0, n - u);
    const __mmask16 m = __mmask16(range_mask(-c, w - c) & st);
    // Left edge (c = -1): expand-load row[0..] into the valid lanes (no pointer before the row).
    const __m512 v = !row    ? _mm512_setzero_ps()
                     : c < 0 ? _mm512_maskz_expandloadu_ps(m, row)
                             : _mm512_maskz_loadu_ps(m, row + c);
    _mm512_mask_storeu_ps(dst + u, st, v);
  }
}

// V[t][ci][16 g + lane] for the 16 tiles from q0 (t = 8 i + j of B^T d B) of one channel plane.
__attribute__((target("avx512f"))) void transform_tiles(const Plan& P, const float* plane, const Seg* seg,
                                                        int ns, float* v, float (*S)[kSW]) {
  for (int r = 0; r < 8; ++r)
    for (int s = 0; s < ns; ++s) {
      const int yy = 6 * seg[s].k - 1 + r;
      const bool in = yy >= 0 && yy < P.h;
      const float* row = in ? plane + std::size_t(yy) * std::size_t(P.w) : nullptr;
      fill_row(row, seg[s].col0, seg[s].u1 - seg[s].u0, P.w, S[r] + seg[s].u0);
    }
  alignas(64) __m512 T[8][8];
  for (int r = 0; r < 8; ++r) {
    __m512 d[8];
    deinterleave6(S[r], d);
    bt8(d, T[r]);
  }
  for (int j = 0; j < 8; ++j) {
    const __m512 col[8] = {T[0][j], T[1][j], T[2][j], T[3][j], T[4][j], T[5][j], T[6][j], T[7][j]};
    __m512 o[8];
    bt8(col, o);
    for (int i = 0; i < 8; ++i) _mm512_store_ps(v + std::size_t(i * 8 + j) * tstride(P.cin), o[i]);
  }
}

// Both vectors of a chunk, channel-major (adjacent pixels of the same rows), prefetching the
// next channel's rows (cin x 8 short row streams are more than the hardware prefetcher follows).
__attribute__((target("avx512f"))) void input_transform(const Plan& P, const float* x, std::size_t q0,
                                                        float* V, float (*S)[kSW]) {
  Seg seg[2][kMaxSeg];
  const int ns[2] = {segments(P, q0, kIn, 1, seg[0]), segments(P, q0 + 16, kIn, 1, seg[1])};
  const std::size_t hw = std::size_t(P.h) * std::size_t(P.w);
  for (int ci = 0; ci < P.cin; ++ci) {
    const float* plane = x + std::size_t(ci) * hw;
    if (ci + 1 < P.cin)
      for (int g = 0; g < 2; ++g)
        for (int s = 0; s < ns[g]; ++s)
          for (int r = 0; r < 8; ++r) {
            const int yy = 6 * seg[g][s].k - 1 + r, c0 = std::max(seg[g][s].col0, 0);
            if (yy < 0 || yy >= P.h || c0 >= P.w) continue;
            const float* row = plane + hw + std::size_t(yy) * std::size_t(P.w) + std::size_t(c0);
            for (int u = 0; u < seg[g][s].u1 - seg[g][s].u0; u += 16)
              _mm_prefetch(reinterpret_cast<const char*>(row + u), _MM_HINT_T0);
          }
    for (int g = 0; g < 2; ++g)
      transform_tiles(P, plane, seg[g], ns[g], V + std::size_t(ci) * kTC + 16 * std::size_t(g), S);
  }
}

// Floats per t of the per-block product buffer Mb[t][c][kTC].
constexpr std::size_t kMbStride = std::size_t(kCB) * kTC + 16;

// Mb[t][c][tile] = sum_ci U_t[cb kCB + c][ci] V_t[ci][tile], the 64 t of one block of kCB output
// channels; its output transform follows at once (the block's products stay in L1/L2).
__attribute__((target("avx512f"))) void products(const Plan& P, const float* U, const float* V, int cb,
                                                 float* Mb) {
  for (int t = 0; t < 64; ++t) {
    __m512 acc[kCB][2];
#pragma GCC unroll 8
    for (int c = 0; c < kCB; ++c) acc[c][0] = acc[c][1] = _mm512_setzero_ps();
    const float* vt = V + std::size_t(t) * tstride(P.cin);
    const float* ut = U + (std::size_t(t) * P.ncob + std::size_t(cb)) * std::size_t(P.cin) * kCB;
    for (int ci = 0; ci < P.cin; ++ci) {
      const __m512 v0 = _mm512_load_ps(vt + std::size_t(ci) * kTC);
      const __m512 v1 = _mm512_load_ps(vt + std::size_t(ci) * kTC + 16);
      const float* u = ut + std::size_t(ci) * kCB;
#pragma GCC unroll 8
      for (int c = 0; c < kCB; ++c) {
        const __m512 b = _mm512_set1_ps(u[c]);
        acc[c][0] = _mm512_fmadd_ps(v0, b, acc[c][0]);
        acc[c][1] = _mm512_fmadd_ps(v1, b, acc[c][1]);
      }
    }
#pragma GCC unroll 8
    for (int c = 0; c < kCB; ++c) {
      float* m = Mb + std::size_t(t) * kMbStride + std::size_t(c) * kTC;
      _mm512_store_ps(m, acc[c][0]);
      _mm512_store_ps(m + 16, acc[c][1]);
    }
  }
}

// Y = A^T M A + epilogue of channel co for the 16 tiles of one vector (mc = its products).
__attribute__((target("avx512f"))) void store_tiles(const Plan& P, const float* mc, const Seg* seg, int ns,
                                                    int co, const float* bias, const Epilogue& ep, float* yc,
                                                    float* O) {
  const __m512 zero = _mm512_setzero_ps();
  __m512 tmp[6][8];
  for (int j = 0; j < 8; ++j) {
    __m512 col[8];
    for (int i = 0; i < 8; ++i) col[i] = _mm512_load_ps(mc + std::size_t(i * 8 + j) * kMbStride);
    __m512 o[6];
    at8(col, o);
    for (int i = 0; i < 6; ++i) tmp[i][j] = o[i];
  }
  const __m512 b = _mm512_set1_ps(bias ? bias[co] : 0.f);
  const __m512 sc = _mm512_set1_ps(ep.scale ? ep.scale[co] : 1.f);
  const __m512 sh = _mm512_set1_ps(ep.shift ? ep.shift[co] : 0.f);
  for (int i = 0; i < 6; ++i) {
    __m512 o[6];
    at8(tmp[i], o);
    for (int j = 0; j < 6; ++j) {
      o[j] = _mm512_add_ps(o[j], b);
      if (ep.relu) o[j] = _mm512_max_ps(o[j], zero);
      if (ep.scale) o[j] = _mm512_fmadd_ps(o[j], sc, sh);
    }
    for (int v = 0; v < 6; ++v) _mm512_store_ps(O + 16 * v, interleave6(o, v));
    for (int s = 0; s < ns; ++s) {
      const int yy = 6 * seg[s].k + i, c0 = seg[s].col0;
      const int n = std::min(seg[s].u1 - seg[s].u0, P.w - c0);
      if (yy >= P.h || n <= 0) continue;
      float* row = yc + std::size_t(yy) * std::size_t(P.w) + std::size_t(c0);
      const float* src = O + seg[s].u0;
      for (int u = 0; u < n; u += 16)
        _mm512_mask_storeu_ps(row + u, range_mask(0, n - u), _mm512_loadu_ps(src + u));
    }
  }
}

// Output channels of block cb for both vectors of the chunk at q0 (the second only if it has
// tiles), channel-major, fetching the next channel's lines ahead of the stores.
__attribute__((target("avx512f"))) void output_transform(const Plan& P, const float* Mb, int cb,
                                                         std::size_t q0, const float* bias,
                                                         const Epilogue& ep, float* y, float* O) {
  Seg seg[2][kMaxSeg];
  const int nv = q0 + 16 < P.tiles ? 2 : 1;
  const int ns[2] = {segments(P, q0, 96, 0, seg[0]), segments(P, q0 + 16, 96, 0, seg[1])};
  const std::size_t hw = std::size_t(P.h) * std::size_t(P.w);
  const int co1 = std::min(P.cout, (cb + 1) * kCB);
  for (int co = cb * kCB; co < co1; ++co) {
    float* yc = y + std::size_t(co) * hw;
    if (co + 1 < co1)
      for (int g = 0; g < nv; ++g)
        for (int s = 0; s < ns[g]; ++s)
          for (int i = 0; i < 6; ++i) {
            const int yy = 6 * seg[g][s].k + i, c0 = seg[g][s].col0;
            const int n = std::min(seg[g][s].u1 - seg[g][s].u0, P.w - c0);
            if (yy >= P.h || n <= 0) continue;
            const float* row = yc + hw + std::size_t(yy) * std::size_t(P.w) + std::size_t(c0);
            for (int u = 0; u < n; u += 16) _mm_prefetch(reinterpret_cast<const char*>(row + u), _MM_HINT_T0);
          }
    for (int g = 0; g < nv; ++g)
      store_tiles(P, Mb + std::size_t(co - cb * kCB) * kTC + 16 * std::size_t(g), seg[g], ns[g], co, bias, ep,
                  yc, O);
  }
}

// o = G g for the 3 taps, 8 output channels per lane (ncnn's winograd63 kernel transform rows).
__attribute__((target("avx512f"), always_inline)) inline void g8v(__m256 g0, __m256 g1, __m256 g2,
                                                                  __m256 o[8]) {
  const __m256 s = _mm256_add_ps(g0, g2), m29 = _mm256_set1_ps(-2.f / 9);
  const __m256 a3 =
      _mm256_add_ps(_mm256_mul_ps(g0, _mm256_set1_ps(1.f / 90)), _mm256_mul_ps(g2, _mm256_set1_ps(2.f / 45)));
  const __m256 b3 = _mm256_mul_ps(g1, _mm256_set1_ps(1.f / 45));
  const __m256 a5 = _mm256_add_ps(_mm256_mul_ps(g0, _mm256_set1_ps(1.f / 45)),
                                  _mm256_mul_ps(g2, _mm256_set1_ps(1.f / 180)));
  const __m256 b5 = _mm256_mul_ps(g1, _mm256_set1_ps(1.f / 90));
  o[0] = g0;
  o[1] = _mm256_mul_ps(_mm256_add_ps(s, g1), m29);
  o[2] = _mm256_mul_ps(_mm256_sub_ps(s, g1), m29);
  o[3] = _mm256_add_ps(a3, b3);
  o[4] = _mm256_sub_ps(a3, b3);
  o[5] = _mm256_add_ps(a5, b5);
  o[6] = _mm256_sub_ps(a5, b5);
  o[7] = g2;
}

// U[t][cob][ci][CB] = (G g G^T)[t], zero for the padded channels; on every call (the weights
// change every training step), the kCB = 8 channels of a block in the lanes of one AVX vector.
static_assert(kCB == 8, "transform_weights: one __m256 lane per channel of a block");
__attribute__((target("avx512f"))) void transform_block(const Plan& P, const float* w, std::size_t cb,
                                                        float* u) {
  const std::size_t tstep = std::size_t(P.ncob) * std::size_t(P.cin) * kCB;  // floats per t
  for (int ci = 0; ci < P.cin; ++ci) {
    alignas(32) float g[9][kCB];
    for (int cc = 0; cc < kCB; ++cc) {
      const std::size_t co = cb * kCB + std::size_t(cc);
      const float* src = w + (co * std::size_t(P.cin) + std::size_t(ci)) * 9;
      for (int k = 0; k < 9; ++k) g[k][cc] = co < std::size_t(P.cout) ? src[k] : 0.f;
    }
    __m256 col[3][8];  // G applied to each kernel column (taps along y)
    for (int k = 0; k < 3; ++k)
      g8v(_mm256_load_ps(g[k]), _mm256_load_ps(g[3 + k]), _mm256_load_ps(g[6 + k]), col[k]);
    float* dst = u + (cb * std::size_t(P.cin) + std::size_t(ci)) * kCB;
    for (int i = 0; i < 8; ++i) {
      __m256 row[8];
      g8v(col[0][i], col[1][i], col[2][i], row);
      for (int j = 0; j < 8; ++j) _mm256_storeu_ps(dst + std::size_t(i * 8 + j) * tstep, row[j]);
    }
  }
}

void transform_weights(const Plan& P, const float* w, std::vector<float>& U, int threads) {
  U.resize(std::size_t(64) * P.ncob * P.cin * kCB);
  float* u = U.data();
  parallel_for(threads, std::size_t(P.ncob), std::size_t(P.cin) * kCB * 100,
               [&](std::size_t b, std::size_t e) {
                 for (std::size_t cb = b; cb < e; ++cb) transform_block(P, w, cb, u);
               });
}

float* aligned64(std::vector<float>& v, std::size_t n) {
  if (v.size() < n + 16) v.resize(n + 16);
  auto p = reinterpret_cast<std::uintptr_t>(v.data());
  return reinterpret_cast<float*>((p + 63) & ~std::uintptr_t(63));
}

}  // namespace

void conv3x3_winograd63(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                        const Epilogue& ep, Workspace& ws) {
  Plan P{};
  P.cin = xs.c;
  P.cout = cout;
  P.h = xs.h;
  P.w = xs.w;
  P.th = (xs.h + 5) / 6;
  P.tw = (xs.w + 5) / 6;
  P.ncob = (cout + kCB - 1) / kCB;
  P.tiles = std::size_t(P.th) * std::size_t(P.tw + 1);
  const int nt = std::max(1, ws.threads);
  transform_weights(P, w, ws.wpk, nt);
  const std::size_t hw = xs.plane();
  const std::size_t chunks = (P.tiles + kTC - 1) / kTC;
  const std::size_t vsize = 64 * tstride(P.cin), msize = 64 * kMbStride;
  if (ws.col.size() < std::size_t(nt)) ws.col.resize(std::size_t(nt));
  if (ws.dw_part.size() < std::size_t(nt)) ws.dw_part.resize(std::size_t(nt));
  for (int t = 0; t < nt; ++t) {
    aligned64(ws.col[std::size_t(t)], vsize);
    aligned64(ws.dw_part[std::size_t(t)], msize);
  }
  for (int n = 0; n < xs.n; ++n) {
    const float* xn = x + std::size_t(n) * xs.c * hw;
    float* yn = y + std::size_t(n) * cout * hw;
    parallel_for_t(nt, chunks, vsize * std::size_t(cout), [&](std::size_t b, std::size_t e, int t) {
      float* V = aligned64(ws.col[std::size_t(t)], vsize);
      float* M = aligned64(ws.dw_part[std::size_t(t)], msize);
      alignas(64) float S[8][kSW] = {};
      alignas(64) float O[96 + 16] = {};
      for (std::size_t c = b; c < e; ++c) {
        const std::size_t q0 = c * kTC;
        input_transform(P, xn, q0, V, S);
        for (int cb = 0; cb < P.ncob; ++cb) {
          products(P, ws.wpk.data(), V, cb, M);
          output_transform(P, M, cb, q0, bias, ep, yn, O);
        }
      }
    });
  }
}

}  // namespace dlsd::cpu::detail
