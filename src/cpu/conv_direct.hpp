// Direct 3x3 convolution with AVX-512 register tiles (chosen at run time; the im2col + sgemm path
// in conv.cpp is the fallback for CPUs without AVX-512F).
#pragma once

#include "dlsd/cpu/kernels.hpp"

namespace dlsd::cpu::detail {

bool has_avx512();
// Same contract as conv3x3_forward (with the epilogue applied at the store).
void conv3x3_direct(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                    const Epilogue& ep, Workspace& ws);

// Winograd F(4x4, 3x3) (conv_winograd.cpp), same contract; AVX-512F only.
void conv3x3_winograd(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                      const Epilogue& ep, Workspace& ws);

}  // namespace dlsd::cpu::detail
