// The register tile of conv_direct.cpp, included once per instruction set with DLSD_ISA (a
// vector-operations struct of conv_direct.cpp: V, L, load, set1, fma, relu, store) and
// DLSD_ISA_TARGET (its GCC target string) defined. A function's target cannot depend on a
// template argument, hence the include instead of one template over the instruction set.
//
// CB output channels x NV vectors of L consecutive output pixels of one row; every pixel sums
// bias, then ci, ky, kx in that order whatever its position, so a tile of the image rounds as the
// whole image does (tiled inference, src/net/tiling.hpp).
template <int NV, int CB>
__attribute__((target(DLSD_ISA_TARGET))) void tile(const float* xrow, const Geometry& g, const float* wk,
                                                    const float* bias, int co0, int ncb, float* yrow,
                                                    std::size_t hw, int x0, const Epilogue& ep) {
  using I = DLSD_ISA;
  typename I::V acc[CB][NV];
#pragma GCC unroll 32
  for (int c = 0; c < CB; ++c)
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[c][v] = I::set1(bias[c]);
  for (int ci = 0; ci < g.cin; ++ci) {
    const float* xc = xrow + std::size_t(ci) * g.wp;
    const float* wc = wk + std::size_t(ci) * 9 * CB;
    // The next-but-one tile of this row reads these lines: the 3 x Cin short streams of a tile
    // are too many for the hardware prefetcher (perf: a third of the cycles stalled on them).
#pragma GCC unroll 3
    for (int ky = 0; ky < 3; ++ky) {
      const float* ahead = xc + std::size_t(ky) * g.row_stride + 2 * I::L * NV;
      __builtin_prefetch(ahead, 0, 3);
      __builtin_prefetch(ahead + I::L * NV, 0, 3);
    }
#pragma GCC unroll 3
    for (int ky = 0; ky < 3; ++ky)
#pragma GCC unroll 3
      for (int kx = 0; kx < 3; ++kx) {
        const float* src = xc + std::size_t(ky) * g.row_stride + kx;
        typename I::V in[NV];
#pragma GCC unroll 4
        for (int v = 0; v < NV; ++v) in[v] = I::load(src + I::L * v);
        const float* wt = wc + (ky * 3 + kx) * CB;
#pragma GCC unroll 32
        for (int c = 0; c < CB; ++c) {
          const typename I::V b = I::set1(wt[c]);
#pragma GCC unroll 4
          for (int v = 0; v < NV; ++v) acc[c][v] = I::fma(in[v], b, acc[c][v]);
        }
      }
  }
  for (int c = 0; c < ncb; ++c) {
    const int co = co0 + c;
    const typename I::V sc = I::set1(ep.scale ? ep.scale[co] : 1.f);
    const typename I::V sh = I::set1(ep.shift ? ep.shift[co] : 0.f);
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      const int left = g.w - x0 - I::L * v;
      if (left <= 0) break;
      typename I::V r = acc[c][v];
      if (ep.relu) r = I::relu(r);
      if (ep.scale) r = I::fma(r, sc, sh);
      I::store(yrow + std::size_t(c) * hw + I::L * v, r, left);
    }
  }
}
