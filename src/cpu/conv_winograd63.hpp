// Winograd F(6x6, 3x3) forward convolution (conv_winograd63.cpp), AVX-512F only. Same contract
// as conv3x3_forward with the fused epilogue; conv3x3_winograd (F(4x4, 3x3)) picks it for the
// layers where it measured faster (docs/cpu.md).
#pragma once

#include "dlsd/cpu/kernels.hpp"

namespace dlsd::cpu::detail {

void conv3x3_winograd63(const float* x, Shape xs, const float* w, const float* bias, int cout, float* y,
                        const Epilogue& ep, Workspace& ws);

}  // namespace dlsd::cpu::detail
