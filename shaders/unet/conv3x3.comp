#version 450
// 3x3 convolution (stride 1, zero pad 1, bias) + ReLU + BatchNorm (eval scale/shift) epilogue,
// facts 1.2 / 1.5. One lane computes 8 consecutive padded pixels x 8 output channels (16 vec4
// accumulators); the input is read with texelFetch from an RGBA32F texel buffer (4 input
// channels per fetch: 10 fetches per row for the 8 pixels' 3 taps), the weights as vec4 over 4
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
  const int x0 = int(gl_GlobalInvocationID.x) * 8;
  const int y = int(gl_GlobalInvocationID.y);
  const int cb = int(gl_GlobalInvocationID.z);
  const int pw = p.w + 2;
  const int plane = plane_size(p.w, p.h);
  if (x0 >= pw || y >= p.h + 2) return;
  const int co4a = 2 * cb, co4b = 2 * cb + 1;
  const bool has_b = co4b < p.cout4;
  const int obase = p.out_base + y * pw + x0;
  if (y == 0 || y == p.h + 1) {
    for (int k = 0; k < 8; ++k) {
      if (x0 + k >= pw) break;
      imageStore(act_out, obase + k + co4a * plane, vec4(0));
      if (has_b) imageStore(act_out, obase + k + co4b * plane, vec4(0));
    }
    return;
  }
  // Everything below is unrolled by hand (named registers, no arrays): llvmpipe keeps
  // dynamically indexed arrays in memory, which costs a factor of several.
  vec4 a0 = vec4(0), a1 = vec4(0), a2 = vec4(0), a3 = vec4(0), a4 = vec4(0), a5 = vec4(0), a6 = vec4(0), a7 = vec4(0);  // channels 0..3
  vec4 b0 = vec4(0), b1 = vec4(0), b2 = vec4(0), b3 = vec4(0), b4 = vec4(0), b5 = vec4(0), b6 = vec4(0), b7 = vec4(0);  // channels 4..7
  const int ibase = p.in_base + (y - 1) * pw + x0 - 1;
  int wb = cb * p.cin4 * 72;
#define DLSD_FMA(acc, v, w0, w1, w2, w3) acc += v.x * w0 + v.y * w1 + v.z * w2 + v.w * w3;
#define DLSD_TAP(v0, v1, v2, v3, v4, v5, v6, v7) \
  { \
    const vec4 wa0 = texelFetch(wts, wb + 0), wa1 = texelFetch(wts, wb + 1); \
    const vec4 wa2 = texelFetch(wts, wb + 2), wa3 = texelFetch(wts, wb + 3); \
    const vec4 wb0 = texelFetch(wts, wb + 4), wb1 = texelFetch(wts, wb + 5); \
    const vec4 wb2 = texelFetch(wts, wb + 6), wb3 = texelFetch(wts, wb + 7); \
    wb += 8; \
    DLSD_FMA(a0, v0, wa0, wa1, wa2, wa3) DLSD_FMA(b0, v0, wb0, wb1, wb2, wb3) \
    DLSD_FMA(a1, v1, wa0, wa1, wa2, wa3) DLSD_FMA(b1, v1, wb0, wb1, wb2, wb3) \
    DLSD_FMA(a2, v2, wa0, wa1, wa2, wa3) DLSD_FMA(b2, v2, wb0, wb1, wb2, wb3) \
    DLSD_FMA(a3, v3, wa0, wa1, wa2, wa3) DLSD_FMA(b3, v3, wb0, wb1, wb2, wb3) \
    DLSD_FMA(a4, v4, wa0, wa1, wa2, wa3) DLSD_FMA(b4, v4, wb0, wb1, wb2, wb3) \
    DLSD_FMA(a5, v5, wa0, wa1, wa2, wa3) DLSD_FMA(b5, v5, wb0, wb1, wb2, wb3) \
    DLSD_FMA(a6, v6, wa0, wa1, wa2, wa3) DLSD_FMA(b6, v6, wb0, wb1, wb2, wb3) \
    DLSD_FMA(a7, v7, wa0, wa1, wa2, wa3) DLSD_FMA(b7, v7, wb0, wb1, wb2, wb3) \
  }
  for (int ci = 0; ci < p.cin4; ++ci) {
    int ib = ibase + ci * plane;
    for (int dy = 0; dy < 3; ++dy, ib += pw) {
      const vec4 r0 = texelFetch(act_in, ib + 0);
      const vec4 r1 = texelFetch(act_in, ib + 1);
      const vec4 r2 = texelFetch(act_in, ib + 2);
      const vec4 r3 = texelFetch(act_in, ib + 3);
      const vec4 r4 = texelFetch(act_in, ib + 4);
      const vec4 r5 = texelFetch(act_in, ib + 5);
      const vec4 r6 = texelFetch(act_in, ib + 6);
      const vec4 r7 = texelFetch(act_in, ib + 7);
      const vec4 r8 = texelFetch(act_in, ib + 8);
      const vec4 r9 = texelFetch(act_in, ib + 9);
      DLSD_TAP(r0, r1, r2, r3, r4, r5, r6, r7)
      DLSD_TAP(r1, r2, r3, r4, r5, r6, r7, r8)
      DLSD_TAP(r2, r3, r4, r5, r6, r7, r8, r9)
    }
  }
#undef DLSD_TAP
#undef DLSD_FMA
  const vec4 bias_a = texelFetch(epi, co4a * 3), scale_a = texelFetch(epi, co4a * 3 + 1),
             shift_a = texelFetch(epi, co4a * 3 + 2);
  const vec4 bias_b = texelFetch(epi, co4b * 3), scale_b = texelFetch(epi, co4b * 3 + 1),
             shift_b = texelFetch(epi, co4b * 3 + 2);
  if (p.relu_bn != 0) {
    a0 = max(a0 + bias_a, vec4(0)) * scale_a + shift_a;
    a1 = max(a1 + bias_a, vec4(0)) * scale_a + shift_a;
    a2 = max(a2 + bias_a, vec4(0)) * scale_a + shift_a;
    a3 = max(a3 + bias_a, vec4(0)) * scale_a + shift_a;
    a4 = max(a4 + bias_a, vec4(0)) * scale_a + shift_a;
    a5 = max(a5 + bias_a, vec4(0)) * scale_a + shift_a;
    a6 = max(a6 + bias_a, vec4(0)) * scale_a + shift_a;
    a7 = max(a7 + bias_a, vec4(0)) * scale_a + shift_a;
    b0 = max(b0 + bias_b, vec4(0)) * scale_b + shift_b;
    b1 = max(b1 + bias_b, vec4(0)) * scale_b + shift_b;
    b2 = max(b2 + bias_b, vec4(0)) * scale_b + shift_b;
    b3 = max(b3 + bias_b, vec4(0)) * scale_b + shift_b;
    b4 = max(b4 + bias_b, vec4(0)) * scale_b + shift_b;
    b5 = max(b5 + bias_b, vec4(0)) * scale_b + shift_b;
    b6 = max(b6 + bias_b, vec4(0)) * scale_b + shift_b;
    b7 = max(b7 + bias_b, vec4(0)) * scale_b + shift_b;
  } else {
    a0 += bias_a;
    b0 += bias_b;
    a1 += bias_a;
    b1 += bias_b;
    a2 += bias_a;
    b2 += bias_b;
    a3 += bias_a;
    b3 += bias_b;
    a4 += bias_a;
    b4 += bias_b;
    a5 += bias_a;
    b5 += bias_b;
    a6 += bias_a;
    b6 += bias_b;
    a7 += bias_a;
    b7 += bias_b;
  }
  // Border columns are written as 0; columns past the padded row are not written.
  const int oa = obase + co4a * plane, ob = obase + co4b * plane;
#define DLSD_STORE(k, va, vb)                                           \
  if (x0 + k < pw) {                                                    \
    const bool border = x0 + k == 0 || x0 + k == pw - 1;                \
    imageStore(act_out, oa + k, border ? vec4(0) : va);                 \
    if (has_b) imageStore(act_out, ob + k, border ? vec4(0) : vb);      \
  }
  DLSD_STORE(0, a0, b0)
  DLSD_STORE(1, a1, b1)
  DLSD_STORE(2, a2, b2)
  DLSD_STORE(3, a3, b3)
  DLSD_STORE(4, a4, b4)
  DLSD_STORE(5, a5, b5)
  DLSD_STORE(6, a6, b6)
  DLSD_STORE(7, a7, b7)
#undef DLSD_STORE
}
