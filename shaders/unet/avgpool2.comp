#version 450
// avgpool2, storage texel buffer output (shaders/common/avgpool2_body.glsl).
#extension GL_GOOGLE_include_directive : require
#include "avgpool2_body.glsl"
