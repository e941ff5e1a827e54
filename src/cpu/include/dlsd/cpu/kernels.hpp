// Layer kernels of the CPU engine (forward and backward), NCHW float32, batch N >= 1.
// Shapes are passed explicitly; every tensor is contiguous [N, C, H, W]. The network layers and
// their order are in ../shared/docs/deeplsd-facts.md section 1; the backward formulas are the
// standard ones (PyTorch autograd semantics), cited at each function.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "dlsd/cpu/host_arena.hpp"
#include "dlsd/net/tiling.hpp"

namespace dlsd::cpu {

struct Shape {
  int n = 0, c = 0, h = 0, w = 0;
  std::size_t plane() const { return std::size_t(h) * std::size_t(w); }
  std::size_t numel() const { return std::size_t(n) * std::size_t(c) * plane(); }
  bool operator==(const Shape&) const = default;
};

// Instruction sets of the 3x3 convolution kernels, in increasing order.
enum class Isa { none, avx2, avx512 };

// Scratch memory of the convolutions (padded inputs, packed weights, im2col bands) and the
// number of threads they may use. Not thread-safe: one per network instance.
struct Workspace {
  int threads = 1;
  bool force_gemm = false;  // use im2col + sgemm even where the AVX2 / AVX-512 kernels run
  // The widest instruction set the kernels may use (the CPU's own is the other limit): tests
  // run the AVX2 kernel on AVX-512 machines with avx2.
  Isa max_isa = Isa::avx512;
  // Winograd F(4x4, 3x3) for 3x3 convolutions whose batch holds at least this many pixels
  // (N * H * W; 0 = never); smaller ones (few tiles per weight) use the direct kernel. Measured
  // crossover, docs/cpu.md. AVX-512 CPUs only.
  std::size_t winograd_min_pixels = 64 * 64;
  std::vector<float> wt;
  // The direct kernel's padded input band. Huge pages matter here: the kernel reads 3 x Cin
  // short lines a row apart, on as many 4 KiB pages (TLB misses); with 2 MiB pages the tiny
  // network's 512x512 forward took 2.2 s instead of 3.0 s on one Zen 2 core (bench_cpu).
  HostArena xpad;
  // Weights rearranged for a kernel (the direct kernel's channel blocks and bias, Winograd's
  // G w G^T), one entry per (weight tensor, layout). With keep_prepared (inference: the weights
  // are fixed) an entry is made once and reused by every later call, tile and image; otherwise
  // (training updates weights in place) it is remade on every call. Whoever changes weights that
  // a kept entry was made from clears `prepared`.
  struct Prepared {
    const float* w = nullptr;
    const float* bias = nullptr;
    int layout = 0;
    std::vector<float> data;
  };
  std::vector<Prepared> prepared;
  bool keep_prepared = false;
  std::vector<std::vector<float>> col, dw_part;  // per thread
  std::vector<std::vector<float>> acc;           // per thread: the sgemm forward's block
  // Position of the tensor's (0, 0) in the whole image at its level (a tile's origin, else 0):
  // the sgemm forward anchors its pixel blocks there so that tiles round as the whole image.
  int origin_x = 0, origin_y = 0;
  // Pixels of the whole image at the tensor's level (0: the tensor is the whole image). The
  // choice between Winograd and the direct kernel (which round differently) is made on it, so a
  // tile or a band of rows takes the kernel the whole image takes.
  std::size_t whole_pixels = 0;
  // Output pixels the caller needs, [x0, x1) x [y0, y1) of the tensor (x1 = 0: all). The direct
  // kernel computes only those (each pixel's sum is the same wherever its tile starts); the
  // other paths compute everything. Outside the window the output is unspecified.
  struct Window {
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  } window;
};

// What a convolution applies to each output before storing it: optional ReLU, then an optional
// per-channel affine y * scale[c] + shift[c] (eval-mode BatchNorm after the ReLU, facts 1.5).
struct Epilogue {
  bool relu = false;
  const float* scale = nullptr;
  const float* shift = nullptr;
};

// `threads` arguments: how many threads a kernel may use (the caller's choice; >= 1).

// 3x3 convolution, stride 1, zero padding 1: y[n,co] = b[co] + sum w[co,ci,ky,kx] x[n,ci,.+ky-1,.+kx-1].
// w is PyTorch's [Cout, Cin, 3, 3]; bias may be null. y has shape {N, Cout, H, W}.
void conv3x3_forward(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                     Workspace& ws, const Epilogue& ep = {});
// Whether conv3x3_forward of a layer whose whole image has `whole_pixels` pixels takes the direct
// kernel, the one path that honours Workspace::window (and whose output pixels depend on their
// 3x3 neighbourhood alone: Winograd's transforms mix a 6x6 patch, so an unspecified pixel
// outside a window could reach a kept one through rounding, or as a NaN).
bool conv3x3_takes_direct(const Workspace& ws, std::size_t whole_pixels);
// Backward of conv3x3_forward given dy {N, Cout, H, W}: dw (+=, [Cout,Cin,3,3]), db (+=, [Cout]),
// dx (overwritten, may be null when the input needs no gradient). dx is the 3x3 convolution of dy
// with the transposed, spatially flipped kernel.
void conv3x3_backward(const float* x, Shape xs, const float* w, int cout, const float* dy, float* dx,
                      float* dw, float* db, Workspace& ws);

// 1x1 convolution: y[n,co,p] = b[co] + sum_ci w[co,ci] x[n,ci,p]; w is [Cout, Cin(,1,1)].
void conv1x1_forward(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y);
void conv1x1_backward(const float* x, Shape xs, const float* w, int cout, const float* dy, float* dx,
                      float* dw, float* db);

// In place y = relu(y) * scale[c] + shift[c]  (ReLU then eval-mode BatchNorm, facts 1.2 / 1.5).
void relu_affine_inplace(float* y, Shape s, const float* scale, const float* shift, int threads = 1);
// In place y = relu(y).
void relu_inplace(float* y, std::size_t n, int threads = 1);

// Training-mode BatchNorm (facts 1.5): per channel batch mean and biased variance over N,H,W;
// out = gamma * (a - mean) * invstd + beta, invstd = 1/sqrt(var + eps). Writes mean, var (biased)
// and invstd [C]. Statistics accumulate in double.
void bn_train_forward(const float* a, Shape s, const float* gamma, const float* beta, float eps, float* out,
                      float* mean, float* var, float* invstd, int threads = 1);
// Backward of bn_train_forward through the batch statistics:
// da = gamma*invstd/M * (M*dy - sum(dy) - xhat*sum(dy*xhat)), dgamma += sum(dy*xhat),
// dbeta += sum(dy). When relu_mask is set, da is multiplied by [a > 0] (the ReLU before BN).
void bn_train_backward(const float* a, Shape s, const float* gamma, const float* mean, const float* invstd,
                       const float* dy, float* da, float* dgamma, float* dbeta, bool relu_mask,
                       int threads = 1);

// Average pool 2x2, stride 2, floor: out {N, C, H/2, W/2}.
void avgpool2_forward(const float* x, Shape xs, float* y, int threads = 1);
// dx (+=) from dy; rows/columns dropped by the floor get nothing.
void avgpool2_backward(Shape xs, const float* dy, float* dx, int threads = 1);

// Bilinear resize, align_corners=False, to (ho, wo) (PyTorch rule with the output size given:
// src = max((dst + 0.5) * in / out - 0.5, 0), upper neighbour clamped). Writes y[n] at
// y + n * y_batch_stride (so the result can land in a channel slice of a concat buffer).
void upsample_bilinear_forward(const float* x, Shape xs, int ho, int wo, float* y, std::size_t y_batch_stride,
                               int threads = 1);
// The same with explicit taps per output row and column (a tile of a larger image, net::upsample_taps).
void upsample_bilinear_forward(const float* x, Shape xs, const std::vector<net::LinearTap>& ty,
                               const std::vector<net::LinearTap>& tx, float* y, std::size_t y_batch_stride,
                               int threads = 1);
// Backward: dx (+=) from dy (read at dy + n * dy_batch_stride).
void upsample_bilinear_backward(Shape xs, int ho, int wo, const float* dy, std::size_t dy_batch_stride,
                                float* dx, int threads = 1);

// Copies x {N, C, H, W} into channels [c0, c0 + C) of y {N, Cy, H, W}.
void copy_channels(const float* x, Shape xs, float* y, int cy, int c0);
// dx (+=) from channels [c0, c0 + C) of dy {N, Cy, H, W}.
void add_channels_back(const float* dy, int cy, int c0, Shape xs, float* dx, int threads = 1);

}  // namespace dlsd::cpu
