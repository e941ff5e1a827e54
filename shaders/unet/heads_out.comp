#version 450
// The heads' 1x1 convs (64 -> 1, bias) and the output transforms (facts 1.3, 1.4):
// DF = r * exp(-relu(x)), AF = pi * sigmoid(x). Writes df then af, row-major H x W floats.
#extension GL_GOOGLE_include_directive : require
#include "dlsd_tensor.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(binding = 0) uniform samplerBuffer df_feat;
layout(binding = 1) uniform samplerBuffer af_feat;
// [head 0..1][c4] weights, then [2 * c4] = (df bias, af bias, 0, 0).
layout(binding = 2) uniform samplerBuffer wts;
layout(std430, binding = 3) writeonly buffer Out { float outv[]; };
layout(push_constant) uniform Push { int w, h, c4, df_base, af_base; float r; } p;

void main() {
  const int idx = linear_index();
  if (idx >= p.w * p.h) return;
  const int y = idx / p.w, x = idx - y * p.w;
  const int plane = plane_size(p.w, p.h), off = (y + 1) * (p.w + 2) + x + 1;
  const vec4 bias = texelFetch(wts, 2 * p.c4);
  float d = bias.x, a = bias.y;
  for (int c = 0; c < p.c4; ++c) {
    d += dot(texelFetch(df_feat, p.df_base + c * plane + off), texelFetch(wts, c));
    a += dot(texelFetch(af_feat, p.af_base + c * plane + off), texelFetch(wts, p.c4 + c));
  }
  outv[idx] = p.r * exp(-max(d, 0.0));
  outv[p.w * p.h + idx] = 3.14159265358979 / (1.0 + exp(-a));
}
