#version 450
// 3x3 conv + ReLU + BN as a workgroup-tiled implicit GEMM through shared memory (GPUs), output
// through a storage buffer (shaders/common/conv3x3_tiled_body.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_SSBO_OUT
#include "conv3x3_tiled_body.glsl"
