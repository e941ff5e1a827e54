#version 450
// 3x3 convolution (stride 1, zero pad 1, bias) + ReLU + BatchNorm (eval scale/shift) epilogue,
// facts 1.2 / 1.5. One lane computes 4 consecutive padded pixels x 8 output channels (8 vec4
// accumulators); the input is read with texelFetch from an RGBA32F texel buffer (4 input
// channels per fetch: 6 fetches per row for the 4 pixels' 3 taps), the weights as vec4 over 4
// output channels. Border pixels of the output are written as 0 (the next conv's padding).
#extension GL_GOOGLE_include_directive : require
#include "dlsd_tensor.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(binding = 0) uniform samplerBuffer act_in;
// [cblock][ci4][tap 0..8][half 0..1][j 0..3]: vec4 = weights of 4 output channels for input
// channel 4*ci4+j.
layout(binding = 1) uniform samplerBuffer wts;
// [co4][0..2]: bias, BN scale, BN shift of 4 output channels.
layout(binding = 2) uniform samplerBuffer epi;
layout(binding = 3, rgba32f) uniform writeonly imageBuffer act_out;
layout(push_constant) uniform Push {
  int w, h;       // unpadded size of input and output
  int cin4;       // input texel planes
  int cout4;      // output texel planes
  int in_base;    // texel index of padded (0, 0) of plane 0
  int out_base;
  int relu_bn;    // 1: ReLU then BN scale/shift; 0: bias only
} p;

void main() {
  const int x0 = int(gl_GlobalInvocationID.x) * 4;
  const int y = int(gl_GlobalInvocationID.y);
  const int cb = int(gl_GlobalInvocationID.z);
  const int pw = p.w + 2;
  const int plane = plane_size(p.w, p.h);
  if (x0 >= pw || y >= p.h + 2) return;
  const int co4a = 2 * cb, co4b = 2 * cb + 1;
  const bool has_b = co4b < p.cout4;
  const int obase = p.out_base + y * pw + x0;
  if (y == 0 || y == p.h + 1) {
    for (int k = 0; k < 4; ++k) {
      if (x0 + k >= pw) break;
      imageStore(act_out, obase + k + co4a * plane, vec4(0));
      if (has_b) imageStore(act_out, obase + k + co4b * plane, vec4(0));
    }
    return;
  }
  vec4 acc[8];
  for (int k = 0; k < 8; ++k) acc[k] = vec4(0);
  const int ibase = p.in_base + (y - 1) * pw + x0 - 1;
  int wb = cb * p.cin4 * 72;
  for (int ci = 0; ci < p.cin4; ++ci) {
    const int ib = ibase + ci * plane;
    for (int dy = 0; dy < 3; ++dy) {
      vec4 r[6];
      for (int k = 0; k < 6; ++k) r[k] = texelFetch(act_in, ib + dy * pw + k);
      for (int dx = 0; dx < 3; ++dx, wb += 8) {
        const vec4 a0 = texelFetch(wts, wb + 0), a1 = texelFetch(wts, wb + 1);
        const vec4 a2 = texelFetch(wts, wb + 2), a3 = texelFetch(wts, wb + 3);
        const vec4 b0 = texelFetch(wts, wb + 4), b1 = texelFetch(wts, wb + 5);
        const vec4 b2 = texelFetch(wts, wb + 6), b3 = texelFetch(wts, wb + 7);
        for (int k = 0; k < 4; ++k) {
          const vec4 v = r[k + dx];
          acc[2 * k] += v.x * a0 + v.y * a1 + v.z * a2 + v.w * a3;
          acc[2 * k + 1] += v.x * b0 + v.y * b1 + v.z * b2 + v.w * b3;
        }
      }
    }
  }
  const vec4 bias_a = texelFetch(epi, co4a * 3), scale_a = texelFetch(epi, co4a * 3 + 1),
             shift_a = texelFetch(epi, co4a * 3 + 2);
  const vec4 bias_b = texelFetch(epi, co4b * 3), scale_b = texelFetch(epi, co4b * 3 + 1),
             shift_b = texelFetch(epi, co4b * 3 + 2);
  for (int k = 0; k < 4; ++k) {
    const int x = x0 + k;
    if (x >= pw) break;
    const bool border = x == 0 || x == pw - 1;
    vec4 va = acc[2 * k] + bias_a, vb = acc[2 * k + 1] + bias_b;
    if (p.relu_bn != 0) {
      va = max(va, vec4(0)) * scale_a + shift_a;
      vb = max(vb, vec4(0)) * scale_b + shift_b;
    }
    imageStore(act_out, obase + k + co4a * plane, border ? vec4(0) : va);
    if (has_b) imageStore(act_out, obase + k + co4b * plane, border ? vec4(0) : vb);
  }
}
