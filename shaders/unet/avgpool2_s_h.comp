#version 450
// fp16 storage (DLSD_FP16) of avgpool2, storage buffer output (shaders/common/avgpool2_body.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_SSBO_OUT
#define DLSD_FP16
#include "avgpool2_body.glsl"
