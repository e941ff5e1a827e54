#version 450
// pack_input, storage buffer output (shaders/common/pack_input_body.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_SSBO_OUT
#include "pack_input_body.glsl"
