// 3x3 and 1x1 convolutions: im2col over bands of rows + OpenBLAS sgemm (threads inside BLAS).
#include <cblas.h>

#include <algorithm>
#include <cstring>

#include "dlsd/cpu/kernels.hpp"
#include "parallel.hpp"

namespace dlsd::cpu {

void set_num_threads(int n) {
  if (n <= 0) n = int(std::max(1u, std::thread::hardware_concurrency()));
  openblas_set_num_threads(n);
}
// The thread count lives in OpenBLAS (its own global), so the engine keeps no mutable static.
int num_threads() {
  return std::max(1, openblas_get_num_threads());
}

namespace {

// Floats per im2col band: ~4 MB keeps the band in L2+L3 while giving sgemm long rows.
constexpr std::size_t kBandFloats = std::size_t(1) << 20;

int band_rows(int cin, int h, int w) {
  const std::size_t per_row = std::size_t(cin) * 9 * std::size_t(w);
  return int(std::clamp<std::size_t>(kBandFloats / std::max<std::size_t>(per_row, 1), 1, h));
}

// col[k][(r - r0) * W + x] = x[ci, r + ky - 1, x + kx - 1] (zero outside), k = ci * 9 + ky * 3 + kx.
void im2col_band(const float* x, int cin, int h, int w, int r0, int r1, float* col) {
  const std::size_t hw = std::size_t(h) * w;
  const std::size_t p = std::size_t(r1 - r0) * w;
  parallel_for(std::size_t(cin) * 9, p, [&](std::size_t kb, std::size_t ke) {
    for (std::size_t k = kb; k < ke; ++k) {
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
  });
}

void add_bias(float* y, int cout, std::size_t hw, const float* bias) {
  parallel_for(std::size_t(cout), hw, [&](std::size_t b, std::size_t e) {
    for (std::size_t c = b; c < e; ++c) {
      float* p = y + c * hw;
      const float v = bias[c];
      for (std::size_t i = 0; i < hw; ++i) p[i] = v;
    }
  });
}

void sum_planes(const float* dy, Shape s, float* db) {
  for (int n = 0; n < s.n; ++n)
    for (int c = 0; c < s.c; ++c) {
      const float* p = dy + (std::size_t(n) * s.c + c) * s.plane();
      double acc = 0;
      for (std::size_t i = 0; i < s.plane(); ++i) acc += p[i];
      db[c] += float(acc);
    }
}

}  // namespace

void conv3x3_forward(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                     Workspace& ws) {
  const int k = xs.c * 9;
  const std::size_t hw = xs.plane();
  const int rows = band_rows(xs.c, xs.h, xs.w);
  float* col = ws.cols(std::size_t(k) * std::size_t(rows) * xs.w);
  for (int n = 0; n < xs.n; ++n) {
    const float* xn = x + std::size_t(n) * xs.c * hw;
    float* yn = y + std::size_t(n) * cout * hw;
    if (bias) add_bias(yn, cout, hw, bias);
    for (int r0 = 0; r0 < xs.h; r0 += rows) {
      const int r1 = std::min(xs.h, r0 + rows);
      const int p = (r1 - r0) * xs.w;
      im2col_band(xn, xs.c, xs.h, xs.w, r0, r1, col);
      cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, cout, p, k, 1.f, w, k, col, p, bias ? 1.f : 0.f,
                  yn + std::size_t(r0) * xs.w, int(hw));
    }
  }
}

void conv3x3_backward(const float* x, Shape xs, const float* w, int cout, const float* dy, float* dx,
                      float* dw, float* db, Workspace& ws) {
  const int k = xs.c * 9;
  const std::size_t hw = xs.plane();
  const Shape ys{xs.n, cout, xs.h, xs.w};
  if (db) sum_planes(dy, ys, db);
  if (dw) {
    const int rows = band_rows(xs.c, xs.h, xs.w);
    float* col = ws.cols(std::size_t(k) * std::size_t(rows) * xs.w);
    for (int n = 0; n < xs.n; ++n) {
      const float* xn = x + std::size_t(n) * xs.c * hw;
      const float* dyn = dy + std::size_t(n) * cout * hw;
      for (int r0 = 0; r0 < xs.h; r0 += rows) {
        const int r1 = std::min(xs.h, r0 + rows);
        const int p = (r1 - r0) * xs.w;
        im2col_band(xn, xs.c, xs.h, xs.w, r0, r1, col);
        cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, cout, k, p, 1.f, dyn + std::size_t(r0) * xs.w,
                    int(hw), col, p, 1.f, dw, k);
      }
    }
  }
  if (dx) {
    // dx = conv3x3(dy, w'), w'[ci][co][ky][kx] = w[co][ci][2-ky][2-kx].
    ws.wt.resize(std::size_t(cout) * k);
    for (int co = 0; co < cout; ++co)
      for (int ci = 0; ci < xs.c; ++ci)
        for (int t = 0; t < 9; ++t)
          ws.wt[(std::size_t(ci) * cout + co) * 9 + t] = w[(std::size_t(co) * xs.c + ci) * 9 + 8 - t];
    conv3x3_forward(dy, ys, ws.wt.data(), nullptr, xs.c, dx, ws);
  }
}

void conv1x1_forward(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y) {
  const std::size_t hw = xs.plane();
  for (int n = 0; n < xs.n; ++n) {
    float* yn = y + std::size_t(n) * cout * hw;
    if (bias) add_bias(yn, cout, hw, bias);
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, cout, int(hw), xs.c, 1.f, w, xs.c,
                x + std::size_t(n) * xs.c * hw, int(hw), bias ? 1.f : 0.f, yn, int(hw));
  }
}

void conv1x1_backward(const float* x, Shape xs, const float* w, int cout, const float* dy, float* dx,
                      float* dw, float* db) {
  const std::size_t hw = xs.plane();
  if (db) sum_planes(dy, {xs.n, cout, xs.h, xs.w}, db);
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
