#version 450
// upcat, storage buffer output (shaders/common/upcat_body.glsl).
#extension GL_GOOGLE_include_directive : require
#define DLSD_SSBO_OUT
#include "upcat_body.glsl"
