// Direct 3x3 convolution with AVX-512 or AVX2 + FMA register tiles (chosen at run time; the
// im2col + sgemm path in conv.cpp is the fallback for CPUs with neither).
#pragma once

#include "dlsd/cpu/kernels.hpp"

namespace dlsd::cpu::detail {

bool has_avx512();
bool has_avx2();  // AVX2 and FMA
// The widest instruction set of this CPU that the kernels use.
Isa best_isa();
// Zero-padded, row-interleaved copy of the input rows r0 - 1 .. r0 + rows of one image x [c][h][w]
// (zero outside it) into xp [rows + 2][c][wp], each row at offset 1; wp >= w + 2.
void pad_rows(const float* x, int c, int h, int w, int r0, int rows, float* xp, int wp, int threads);
// The prepared weights of (w, bias, layout) (Workspace::prepared; layout: the direct kernel's
// channel block, or kPreparedWinograd): `fresh` says that the caller must fill them (a new or a
// scratch entry).
constexpr int kPreparedWinograd = -1;
std::vector<float>& prepared_weights(Workspace& ws, const float* w, const float* bias, int layout,
                                     bool& fresh);

// Same contract as conv3x3_forward (with the epilogue applied at the store); isa is avx512 or
// avx2 (the CPU must have it).
void conv3x3_direct(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                    const Epilogue& ep, Workspace& ws, Isa isa);

// Winograd F(4x4, 3x3) (conv_winograd.cpp), same contract; AVX-512F only.
void conv3x3_winograd(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                      const Epilogue& ep, Workspace& ws);

// Weight gradient dw (+=) through the Winograd domain (conv_winograd.cpp): dU_t = sum over tiles
// of (A dY A^T)_t (B^T x B)_t^T, dw = G^T dU G. AVX-512F only.
void conv3x3_winograd_dweight(const float* x, Shape xs, int cout, const float* dy, float* dw, Workspace& ws);

}  // namespace dlsd::cpu::detail
