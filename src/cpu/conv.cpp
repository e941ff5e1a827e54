// 3x3 and 1x1 convolutions. Forward (and the input gradient, a forward with the flipped kernel)
// run the direct kernel of conv_direct.cpp (AVX-512 or AVX2 + FMA) or AVX-512 Winograd when the
// CPU has them, otherwise im2col over blocks of pixels + OpenBLAS sgemm. The weight gradient is im2col +
// sgemm (a GEMM whose inner dimension is the pixel count, where sgemm is efficient). OpenBLAS runs
// single-threaded inside our own threads, each on its own band: no OpenBLAS worker threads spinning between
// calls.
#include <cblas.h>

#include <algorithm>
#include <cstring>

#include "conv_direct.hpp"
#include "dlsd/cpu/kernels.hpp"
#include "dlsd/parallel.hpp"

namespace dlsd::cpu {

namespace {

// Floats per im2col band: ~2 MB keeps the band in L2 while giving sgemm long rows.
constexpr std::size_t kBandFloats = std::size_t(1) << 19;

int band_rows(int cin, int h, int w) {
  const std::size_t per_row = std::size_t(cin) * 9 * std::size_t(w);
  return int(std::clamp<std::size_t>(kBandFloats / std::max<std::size_t>(per_row, 1), 1, h));
}

// The engine parallelizes itself (parallel.hpp). OpenBLAS's own pool, once a call has woken it,
// spins in sched_yield for a while after every call and takes a core from our threads: with the
// direct 3x3 kernel the only sgemm calls left in inference are the 1x1 heads, and one 2-thread
// sgemm there cost a 640x480 image 0.5-1 s of system time in batches. Every sgemm caller sets it.
void single_threaded_blas() {
  openblas_set_num_threads(1);
}

// col[k][(r - r0) * W + x] = x[ci, r + ky - 1, x + kx - 1] (zero outside), k = ci * 9 + ky * 3 + kx.
void im2col_band(const float* x, int cin, int h, int w, int r0, int r1, float* col) {
  const std::size_t hw = std::size_t(h) * w;
  const std::size_t p = std::size_t(r1 - r0) * w;
  for (std::size_t k = 0; k < std::size_t(cin) * 9; ++k) {
    const int ci = int(k / 9), ky = int(k % 9) / 3, kx = int(k % 3);
    float* dst = col + k * p;
    for (int r = r0; r < r1; ++r, dst += w) {
      const int sy = r + ky - 1;
      if (sy < 0 || sy >= h) {
        std::memset(dst, 0, sizeof(float) * std::size_t(w));
        continue;
      }
      const float* src = x + ci * hw + std::size_t(sy) * w;
      if (kx == 1) {
        std::memcpy(dst, src, sizeof(float) * std::size_t(w));
      } else if (kx == 0) {
        dst[0] = 0.f;
        std::memcpy(dst + 1, src, sizeof(float) * std::size_t(w - 1));
      } else {
        std::memcpy(dst, src + 1, sizeof(float) * std::size_t(w - 1));
        dst[w - 1] = 0.f;
      }
    }
  }
}

float* thread_col(Workspace& ws, int t, std::size_t n) {
  if (ws.col.size() < std::size_t(ws.threads)) ws.col.resize(std::size_t(ws.threads));
  auto& v = ws.col[std::size_t(t)];
  if (v.size() < n) v.resize(n);
  return v.data();
}

void sum_planes(const float* dy, Shape s, float* db, int threads) {
  parallel_for(threads, std::size_t(s.c), std::size_t(s.n) * s.plane(), [&](std::size_t b, std::size_t e) {
    for (std::size_t c = b; c < e; ++c) {
      double acc = 0;
      for (int n = 0; n < s.n; ++n) {
        const float* p = dy + (std::size_t(n) * s.c + c) * s.plane();
        float part = 0.f;  // float partial per plane row block, double across planes
        for (std::size_t i = 0; i < s.plane(); ++i) part += p[i];
        acc += part;
      }
      db[c] += float(acc);
    }
  });
}

// Bands of all images as one work list: item = (image, first row).
struct Bands {
  int rows, per_image;
  std::size_t count;
};
Bands bands(Shape xs) {
  const int rows = band_rows(xs.c, xs.h, xs.w);
  const int per = (xs.h + rows - 1) / rows;
  return {rows, per, std::size_t(xs.n) * std::size_t(per)};
}

// OpenBLAS's sgemm does not give a column the same rounding at every position of the product
// (its column blocks and edge kernels sum in different orders; measured with shifted inputs), so
// a band of rows would round a pixel differently in a tile than in the whole image. The forward
// therefore multiplies fixed blocks of kBlockW x block_rows(k) pixels on a grid anchored at the
// whole image's origin (Workspace::origin_x/y), padded with zeros to full size where the tensor
// ends: every call has the same shape and each pixel the same place in it, whatever the tiling.
// Wide blocks for the shallow layers (long copies), narrow ones for the deep layers, whose
// tensors are narrow (less zero padding); both depend on the layer only (measured, docs/cpu.md).
struct BlockShape {
  int w, rows;
};
BlockShape block_shape(int k) {
  const int w = k <= 600 ? 64 : 32;
  return {w, int(std::clamp<std::size_t>(kBandFloats / (std::size_t(k) * std::size_t(w)), 1, 64))};
}

// col[k][r * bw + c] = x[ci, r0 + r + ky - 1, c0 + c + kx - 1] for the block at local (r0, c0)
// (r0, c0 may be negative), zero outside the tensor; k = ci * 9 + ky * 3 + kx.
void im2col_block(const float* x, int cin, int h, int w, int r0, int c0, BlockShape bs, float* col) {
  const int kBlockW = bs.w, rows = bs.rows;
  const std::size_t hw = std::size_t(h) * w, p = std::size_t(rows) * kBlockW;
  for (std::size_t k = 0; k < std::size_t(cin) * 9; ++k) {
    const int ci = int(k / 9), ky = int(k % 9) / 3, kx = int(k % 3);
    float* dst = col + k * p;
    for (int r = 0; r < rows; ++r, dst += kBlockW) {
      const int sy = r0 + r + ky - 1;
      const int lo = std::clamp(1 - kx - c0, 0, kBlockW), hi = std::clamp(w + 1 - kx - c0, lo, kBlockW);
      if (sy < 0 || sy >= h || lo >= hi) {
        std::fill(dst, dst + kBlockW, 0.f);
        continue;
      }
      std::fill(dst, dst + lo, 0.f);
      std::memcpy(dst + lo, x + ci * hw + std::size_t(sy) * w + std::size_t(c0 + lo + kx - 1),
                  sizeof(float) * std::size_t(hi - lo));
      std::fill(dst + hi, dst + kBlockW, 0.f);
    }
  }
}

void conv3x3_gemm(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                  Workspace& ws, const Epilogue& ep) {
  single_threaded_blas();
  const int k = xs.c * 9;
  const BlockShape bs = block_shape(k);
  const int kBlockW = bs.w, rows = bs.rows, p = rows * kBlockW;
  const std::size_t hw = xs.plane();
  // Blocks on the global grid that cover the tensor (local = global - origin).
  auto first = [](int o, int b) { return (o >= 0 ? o / b : -((-o + b - 1) / b)); };
  const int bx0 = first(ws.origin_x, kBlockW), by0 = first(ws.origin_y, rows);
  const int nbx = first(ws.origin_x + xs.w - 1, kBlockW) - bx0 + 1;
  const int nby = first(ws.origin_y + xs.h - 1, rows) - by0 + 1;
  const std::size_t per_image = std::size_t(nbx) * std::size_t(nby);
  if (ws.acc.size() < std::size_t(ws.threads)) ws.acc.resize(std::size_t(ws.threads));
  for (int t = 0; t < ws.threads; ++t) {
    thread_col(ws, t, std::size_t(k) * p);
    if (ws.acc[std::size_t(t)].size() < std::size_t(cout) * p)
      ws.acc[std::size_t(t)].resize(std::size_t(cout) * p);
  }
  parallel_for_t(ws.threads, std::size_t(xs.n) * per_image, std::size_t(k) * p * cout,
                 [&](std::size_t b, std::size_t e, int t) {
                   float* col = ws.col[std::size_t(t)].data();
                   float* acc = ws.acc[std::size_t(t)].data();
                   for (std::size_t it = b; it < e; ++it) {
                     const int n = int(it / per_image), blk = int(it % per_image);
                     const int r0 = (by0 + blk / nbx) * rows - ws.origin_y,
                               c0 = (bx0 + blk % nbx) * kBlockW - ws.origin_x;
                     im2col_block(x + std::size_t(n) * xs.c * hw, xs.c, xs.h, xs.w, r0, c0, bs, col);
                     cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, cout, p, k, 1.f, w, k, col, p,
                                 0.f, acc, p);
                     const int ry0 = std::max(r0, 0), ry1 = std::min(r0 + rows, xs.h);
                     const int cx0 = std::max(c0, 0), cx1 = std::min(c0 + kBlockW, xs.w);
                     float* yn = y + std::size_t(n) * cout * hw;
                     for (int c = 0; c < cout; ++c) {
                       const float bb = bias ? bias[c] : 0.f;
                       const float sc = ep.scale ? ep.scale[c] : 1.f, sh = ep.shift ? ep.shift[c] : 0.f;
                       for (int r = ry0; r < ry1; ++r) {
                         const float* a = acc + std::size_t(c) * p + std::size_t(r - r0) * kBlockW;
                         float* q = yn + std::size_t(c) * hw + std::size_t(r) * xs.w;
                         for (int i = cx0; i < cx1; ++i) {
                           float v = a[i - c0] + bb;
                           if (ep.relu) v = std::max(v, 0.f);
                           q[i] = ep.scale ? v * sc + sh : v;
                         }
                       }
                     }
                   }
                 });
}

Isa kernel_isa(const Workspace& ws) {
  return ws.force_gemm ? Isa::none : std::min(detail::best_isa(), ws.max_isa);
}

}  // namespace

bool conv3x3_takes_direct(const Workspace& ws, std::size_t whole_pixels) {
  const Isa isa = kernel_isa(ws);
  if (isa == Isa::none) return false;
  return !(isa == Isa::avx512 && ws.winograd_min_pixels > 0 && whole_pixels >= ws.winograd_min_pixels);
}

void conv3x3_forward(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                     Workspace& ws, const Epilogue& ep) {
  ws.threads = std::max(1, ws.threads);
  const Isa isa = kernel_isa(ws);
  const std::size_t pixels = std::size_t(xs.n) * (ws.whole_pixels ? ws.whole_pixels : xs.plane());
  if (conv3x3_takes_direct(ws, pixels))
    detail::conv3x3_direct(x, xs, w, bias, cout, y, ep, ws, isa);
  else if (isa != Isa::none)
    detail::conv3x3_winograd(x, xs, w, bias, cout, y, ep, ws);
  else
    conv3x3_gemm(x, xs, w, bias, cout, y, ws, ep);
}

void conv3x3_backward(const float* x, Shape xs, const float* w, int cout, const float* dy, float* dx,
                      float* dw, float* db, Workspace& ws) {
  ws.keep_prepared = false;  // the input gradient convolves with ws.wt, whose contents change per layer
  ws.threads = std::max(1, ws.threads);
  const int k = xs.c * 9;
  const std::size_t hw = xs.plane();
  const Shape ys{xs.n, cout, xs.h, xs.w};
  if (db) sum_planes(dy, ys, db, ws.threads);
  const bool wino = kernel_isa(ws) == Isa::avx512 && ws.winograd_min_pixels > 0 &&
                    std::size_t(xs.n) * hw >= ws.winograd_min_pixels;
  if (dw && wino) {
    detail::conv3x3_winograd_dweight(x, xs, cout, dy, dw, ws);
  } else if (dw) {
    // dW = sum over bands of dy_band [Cout x P] * col_band^T [P x K]; one partial sum per thread.
    single_threaded_blas();
    const Bands B = bands(xs);
    const std::size_t nw = std::size_t(cout) * k;
    ws.dw_part.resize(std::size_t(ws.threads));
    for (int t = 0; t < ws.threads; ++t) {
      thread_col(ws, t, std::size_t(k) * B.rows * xs.w);
      ws.dw_part[std::size_t(t)].assign(nw, 0.f);
    }
    parallel_for_t(
        ws.threads, B.count, std::size_t(k) * B.rows * xs.w * cout, [&](std::size_t b, std::size_t e, int t) {
          float* col = ws.col[std::size_t(t)].data();
          float* part = ws.dw_part[std::size_t(t)].data();
          for (std::size_t it = b; it < e; ++it) {
            const int n = int(it / std::size_t(B.per_image));
            const int r0 = int(it % std::size_t(B.per_image)) * B.rows, r1 = std::min(xs.h, r0 + B.rows);
            const int p = (r1 - r0) * xs.w;
            im2col_band(x + std::size_t(n) * xs.c * hw, xs.c, xs.h, xs.w, r0, r1, col);
            cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, cout, k, p, 1.f,
                        dy + std::size_t(n) * cout * hw + std::size_t(r0) * xs.w, int(hw), col, p, 1.f, part,
                        k);
          }
        });
    for (int t = 0; t < ws.threads; ++t) {
      const float* part = ws.dw_part[std::size_t(t)].data();
      for (std::size_t i = 0; i < nw; ++i) dw[i] += part[i];
    }
  }
  if (dx) {
    // dx = conv3x3(dy, w'), w'[ci][co][ky][kx] = w[co][ci][2-ky][2-kx].
    ws.wt.resize(std::size_t(cout) * k);
    for (int co = 0; co < cout; ++co)
      for (int ci = 0; ci < xs.c; ++ci)
        for (int t = 0; t < 9; ++t)
          ws.wt[(std::size_t(ci) * cout + co) * 9 + t] = w[(std::size_t(co) * xs.c + ci) * 9 + 8 - t];
    conv3x3_forward(dy, ys, ws.wt.data(), nullptr, xs.c, dx, ws);  // no conv path touches ws.wt
  }
}

void conv1x1_forward(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y) {
  single_threaded_blas();
  const std::size_t hw = xs.plane();
  for (int n = 0; n < xs.n; ++n) {
    float* yn = y + std::size_t(n) * cout * hw;
    for (int c = 0; c < cout; ++c) std::fill_n(yn + std::size_t(c) * hw, hw, bias ? bias[c] : 0.f);
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, cout, int(hw), xs.c, 1.f, w, xs.c,
                x + std::size_t(n) * xs.c * hw, int(hw), 1.f, yn, int(hw));
  }
}

void conv1x1_backward(const float* x, Shape xs, const float* w, int cout, const float* dy, float* dx,
                      float* dw, float* db) {
  single_threaded_blas();
  const std::size_t hw = xs.plane();
  if (db) sum_planes(dy, {xs.n, cout, xs.h, xs.w}, db, 1);
  for (int n = 0; n < xs.n; ++n) {
    const float* dyn = dy + std::size_t(n) * cout * hw;
    const float* xn = x + std::size_t(n) * xs.c * hw;
    if (dw)
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, cout, xs.c, int(hw), 1.f, dyn, int(hw), xn,
                  int(hw), 1.f, dw, xs.c);
    if (dx)
      cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, xs.c, int(hw), cout, 1.f, w, xs.c, dyn, int(hw),
                  0.f, dx + std::size_t(n) * xs.c * hw, int(hw));
  }
}

}  // namespace dlsd::cpu
