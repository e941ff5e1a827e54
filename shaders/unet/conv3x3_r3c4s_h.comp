#version 450
// fp16 storage (DLSD_FP16) of 3x3 conv + ReLU + BN, 8 pixels x 3 rows x 4 output channels per lane, output through a storage buffer (shaders/common/conv3x3_rows.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_ROWS 3
#define DLSD_COUT 4
#define DLSD_SSBO_OUT
#define DLSD_FP16
#include "conv3x3_rows.glsl"
