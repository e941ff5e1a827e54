#version 450
// fp16 storage (DLSD_FP16) of upcat, storage buffer output (shaders/common/upcat_body.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_SSBO_OUT
#define DLSD_FP16
#include "upcat_body.glsl"
