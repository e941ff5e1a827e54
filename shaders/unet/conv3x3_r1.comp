#version 450
// 3x3 conv + ReLU + BN, 8 pixels x 8 output channels per lane (shaders/common/conv3x3_rows.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_ROWS 1
#define DLSD_COUT 8
#include "conv3x3_rows.glsl"
