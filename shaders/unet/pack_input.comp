#version 450
// pack_input, storage texel buffer output (shaders/common/pack_input_body.glsl).
#extension GL_GOOGLE_include_directive : require
#include "pack_input_body.glsl"
