// Body of conv3x3_tiled.comp (and its fp16 twin): 3x3 convolution (stride 1, zero pad 1, bias)
// + ReLU + BatchNorm epilogue (facts 1.2 / 1.5) as a workgroup-tiled implicit GEMM for GPUs:
// M = output pixels, N = output channels (one 8-channel weight block per workgroup), K = 9 taps x
// input channels. Same bindings, push block, weight and activation layout as conv3x3_rows.glsl.
//
// A workgroup of TW x TH lanes owns a tile of (TW * PX) x TH padded output pixels and 8 output
// channels. For each input texel plane (4 channels) it stages, in shared memory, the tile's input
// with a one-pixel halo ((TW * PX + 2) x (TH + 2) texels) and the block's 72 weight texels
// (9 taps x 4 input channels x 2 halves), then every lane accumulates PX pixels x 8 channels from
// shared memory: each staged input texel is read by up to 9 taps x 2 halves and each weight by
// every lane, instead of once per use from global memory. Lane (lx, ly) owns the pixels
// x0 + lx + k * TW (k < PX), so neighbouring lanes touch neighbouring texels (coalesced loads and
// stores, no shared-memory bank conflicts on the strided reads).
//
// The tile covers padded coordinates, so border pixels of the output are written as 0 by the
// lanes that own them (the next conv's zero padding); their input reads are clamped into the
// plane (clamping never changes an interior pixel's taps, which lie in [0, w+1] x [0, h+1]).
// TW, TH and PX are specialization constants chosen from the device limits
// (src/vknet/ops.cpp tile_config): TW * TH <= maxComputeWorkGroupInvocations and the staged
// tile fits maxComputeSharedMemorySize.
#include "dlsd_tensor.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 1) const uint dlsd_local_size_y = 8u;  // = local_size_y
const int TH = int(dlsd_local_size_y);
layout(constant_id = 3) const int PX = 1;  // pixels per lane along x (at most 4)
const int TW = int(dlsd_local_size_x);
const int SW = TW * PX + 2, SH = TH + 2;  // staged input tile with its halo

layout(binding = 0) uniform samplerBuffer act_in;
layout(binding = 1) uniform samplerBuffer wts;  // [cblock][ci4][tap][half][j]
layout(binding = 2) uniform samplerBuffer epi;  // [co4][bias, scale, shift]
#define DLSD_OUT_BINDING 3
#include "dlsd_out.glsl"
layout(push_constant) uniform Push {
  int w, h, cin4, cout4, in_base, out_base, relu_bn;
  int cb_tile;  // unused here (the rows shaders' workgroup order)
  int cb_first, cb_count, out_plane0;
} p;

shared vec4 s_in[SW * SH];
shared vec4 s_w[72];

void main() {
  const int lx = int(gl_LocalInvocationID.x), ly = int(gl_LocalInvocationID.y);
  const int lane = ly * TW + lx, lanes = TW * TH;
  const int x0 = int(gl_WorkGroupID.x) * TW * PX, y0 = int(gl_WorkGroupID.y) * TH;  // padded
  const int cb = p.cb_first + int(gl_WorkGroupID.z);
  const int pw = p.w + 2, ph = p.h + 2, plane = pw * ph;

  vec4 acc[8];  // pixel k: acc[2k] = channels 0..3, acc[2k+1] = 4..7 of the block
  for (int k = 0; k < 8; ++k) acc[k] = vec4(0);

  for (int ci = 0; ci < p.cin4; ++ci) {
    const int ib = p.in_base + ci * plane;
    for (int t = lane; t < SW * SH; t += lanes) {
      const int sy = t / SW, sx = t - sy * SW;
      const int gx = clamp(x0 - 1 + sx, 0, pw - 1), gy = clamp(y0 - 1 + sy, 0, ph - 1);
      s_in[t] = texelFetch(act_in, ib + gy * pw + gx);
    }
    const int wb = (cb * p.cin4 + ci) * 72;
    for (int t = lane; t < 72; t += lanes) s_w[t] = texelFetch(wts, wb + t);
    barrier();
    for (int dy = 0; dy < 3; ++dy)
      for (int dx = 0; dx < 3; ++dx) {
        const int tw = (dy * 3 + dx) * 8;
        const vec4 a0 = s_w[tw], a1 = s_w[tw + 1], a2 = s_w[tw + 2], a3 = s_w[tw + 3];
        const vec4 b0 = s_w[tw + 4], b1 = s_w[tw + 5], b2 = s_w[tw + 6], b3 = s_w[tw + 7];
        const int row = (ly + dy) * SW + lx + dx;
        for (int k = 0; k < PX; ++k) {
          const vec4 v = s_in[row + k * TW];
          acc[2 * k] += v.x * a0 + v.y * a1 + v.z * a2 + v.w * a3;
          acc[2 * k + 1] += v.x * b0 + v.y * b1 + v.z * b2 + v.w * b3;
        }
      }
    barrier();  // the next plane overwrites the staged tile
  }

  const int y = y0 + ly;
  if (y >= ph) return;
  const int co4a = 2 * cb, co4b = co4a + 1;
  const bool has_b = co4b < p.cout4;
  const vec4 bias_a = texelFetch(epi, co4a * 3), scale_a = texelFetch(epi, co4a * 3 + 1),
             shift_a = texelFetch(epi, co4a * 3 + 2);
  const vec4 bias_b = texelFetch(epi, co4b * 3), scale_b = texelFetch(epi, co4b * 3 + 1),
             shift_b = texelFetch(epi, co4b * 3 + 2);
  const int oa = p.out_base + (co4a - p.out_plane0) * plane + y * pw;
  const int ob = oa + plane;
  const bool border_row = y == 0 || y == ph - 1;
  for (int k = 0; k < PX; ++k) {
    const int x = x0 + lx + k * TW;
    if (x >= pw) break;
    vec4 a = vec4(0), b = vec4(0);
    if (!border_row && x != 0 && x != pw - 1) {
      a = acc[2 * k] + bias_a;
      b = acc[2 * k + 1] + bias_b;
      if (p.relu_bn != 0) {
        a = max(a, vec4(0)) * scale_a + shift_a;
        b = max(b, vec4(0)) * scale_b + shift_b;
      }
    }
    DLSD_OUT(oa + x, a);
    if (has_b) DLSD_OUT(ob + x, b);
  }
}
