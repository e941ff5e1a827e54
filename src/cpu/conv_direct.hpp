// Direct 3x3 convolution with AVX-512 register tiles (chosen at run time; the im2col + sgemm path
// in conv.cpp is the fallback for CPUs without AVX-512F).
#pragma once

#include "dlsd/cpu/kernels.hpp"

namespace dlsd::cpu::detail {

bool has_avx512();
// Zero-padded copy of one image x [c][h][w] into xp [c][hp][wp] at offset (1, 1); hp >= h + 2,
// wp >= w + 2. Only the border is zeroed.
void pad_image(const float* x, int c, int h, int w, float* xp, int hp, int wp, int threads);
// Same contract as conv3x3_forward (with the epilogue applied at the store).
void conv3x3_direct(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                    const Epilogue& ep, Workspace& ws);

// Winograd F(4x4, 3x3) (conv_winograd.cpp), same contract; AVX-512F only.
void conv3x3_winograd(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                      const Epilogue& ep, Workspace& ws);

// Weight gradient dw (+=) through the Winograd domain (conv_winograd.cpp): dU_t = sum over tiles
// of (A dY A^T)_t (B^T x B)_t^T, dw = G^T dU G. AVX-512F only.
void conv3x3_winograd_dweight(const float* x, Shape xs, int cout, const float* dy, float* dw, Workspace& ws);

}  // namespace dlsd::cpu::detail
