#version 450
// upcat, storage texel buffer output (shaders/common/upcat_body.glsl).
#extension GL_GOOGLE_include_directive : require
#include "upcat_body.glsl"
