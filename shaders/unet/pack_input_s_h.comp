#version 450
// fp16 storage (DLSD_FP16) of pack_input, storage buffer output (shaders/common/pack_input_body.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_SSBO_OUT
#define DLSD_FP16
#include "pack_input_body.glsl"
