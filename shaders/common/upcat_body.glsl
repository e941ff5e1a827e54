// Body of shaders/unet/upcat.comp and upcat_s.comp (DLSD_SSBO_OUT: output as a storage buffer).
// cat([bilinear_up(dec -> skip size), skip]) along channels (facts 1.2), one invocation per
// padded output texel, dispatched as (column, row, texel plane): no integer divisions (scalar
// on llvmpipe: 8 per vector each). PyTorch align_corners=False with an explicit size:
// src = max((dst + 0.5) * in / out - 0.5, 0), i0 = floor(src), i1 = min(i0 + 1, in - 1), taken
// over the whole image: a tile of it (dlsd/net/tiling.hpp) passes the whole image's sizes at both
// levels and its origins there, and local indices are clamped to the tile (as net::linear_taps).
#include "dlsd_tensor.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(binding = 0) uniform samplerBuffer dec;
layout(binding = 1) uniform samplerBuffer skip;
#define DLSD_OUT_BINDING 2
#include "dlsd_out.glsl"
layout(push_constant) uniform Push {
  int wi, hi;       // decoder tensor size
  int wo, ho;       // skip (= output) size
  int c4_dec, c4_skip;
  int dec_base, skip_base, out_base;
  int c_first;      // output texel plane of z = 0 (out_base is the padded (0, 0) of that plane)
  int wi_full, hi_full, wo_full, ho_full;  // the whole image's sizes at both levels
  int xi0, yi0, xo0, yo0;                  // the tile's origin at both levels
} p;

void main() {
  const int pwo = p.wo + 2, planeo = plane_size(p.wo, p.ho);
  const int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y);
  const int c = int(gl_GlobalInvocationID.z) + p.c_first;
  if (x >= pwo || y >= p.ho + 2) return;
  const int r = y * pwo + x, idx = int(gl_GlobalInvocationID.z) * planeo + r;
  vec4 v = vec4(0);
  if (!is_border(x, y, p.wo, p.ho)) {
    if (c < p.c4_dec) {
      const float sy = max((float(y - 1 + p.yo0) + 0.5) * (float(p.hi_full) / float(p.ho_full)) - 0.5, 0.0);
      const float sx = max((float(x - 1 + p.xo0) + 0.5) * (float(p.wi_full) / float(p.wo_full)) - 0.5, 0.0);
      const int gy0 = min(int(sy), p.hi_full - 1), gx0 = min(int(sx), p.wi_full - 1);
      const int y0 = clamp(gy0 - p.yi0, 0, p.hi - 1), x0 = clamp(gx0 - p.xi0, 0, p.wi - 1);
      const int y1 = clamp(min(gy0 + 1, p.hi_full - 1) - p.yi0, 0, p.hi - 1);
      const int x1 = clamp(min(gx0 + 1, p.wi_full - 1) - p.xi0, 0, p.wi - 1);
      const float ly = sy - float(gy0), lx = sx - float(gx0);
      const int pwi = p.wi + 2;
      const int b = p.dec_base + c * plane_size(p.wi, p.hi);
      const vec4 v00 = texelFetch(dec, b + (y0 + 1) * pwi + x0 + 1), v01 = texelFetch(dec, b + (y0 + 1) * pwi + x1 + 1);
      const vec4 v10 = texelFetch(dec, b + (y1 + 1) * pwi + x0 + 1), v11 = texelFetch(dec, b + (y1 + 1) * pwi + x1 + 1);
      v = (1.0 - ly) * ((1.0 - lx) * v00 + lx * v01) + ly * ((1.0 - lx) * v10 + lx * v11);
    } else {
      v = texelFetch(skip, p.skip_base + (c - p.c4_dec) * planeo + r);
    }
  }
  DLSD_OUT(p.out_base + idx, v);
}
