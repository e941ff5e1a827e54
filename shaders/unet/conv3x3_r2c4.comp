#version 450
// 3x3 conv + ReLU + BN, 8 pixels x 2 rows x 4 output channels per lane (shaders/common/conv3x3_rows.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_ROWS 2
#define DLSD_COUT 4
#include "conv3x3_rows.glsl"
