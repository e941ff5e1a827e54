#version 450
// avgpool2, storage buffer output (shaders/common/avgpool2_body.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_SSBO_OUT
#include "avgpool2_body.glsl"
