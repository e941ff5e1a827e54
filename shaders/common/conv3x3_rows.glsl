// Body of the conv3x3_r1 / _r2c4 / _r3c4 shaders (define DLSD_ROWS = 1, 2 or 3 and DLSD_COUT =
// 8 or 4 output channels per lane before including): 3x3 convolution (stride 1, zero pad 1,
// bias) + ReLU + BatchNorm (eval scale/shift) epilogue, facts 1.2 / 1.5. Same bindings, push
// block (plus cb_tile) and weight layout as conv3x3.comp.
//
// One lane computes 8 consecutive interior pixels x DLSD_ROWS rows x DLSD_COUT output
// channels. Lanes are numbered over the interior blocks only (ceil(w/8) x ceil(h/R) per
// output-channel block, flattened, so consecutive lanes of a workgroup continue on the next
// row): no lane of a workgroup idles on a narrow tensor (the old per-row grid used 16 lanes for
// the 9 blocks of a 64-pixel row) and no lane computes a border pixel. The lanes at the
// tensor's edges also write the zero border (the next conv's padding).
//
// On llvmpipe every texelFetch is a gather (also at a uniform address) and the fetches cost
// more than the multiply-adds they feed, so the block per lane is chosen to need few fetches
// per multiply-add without too many accumulators: per input texel plane a lane fetches
// 9 * DLSD_COUT weight texels and (DLSD_ROWS + 2) * 10 input texels for 288 * DLSD_ROWS *
// DLSD_COUT multiply-adds. 8 px x 3 rows x 4 channels (24 vec4 accumulators, 86 fetches per
// 3456) is the fastest measured; 32 accumulators (8 x 4 x 4, 8 x 2 x 8, 8 x 1 x 16) were 15%
// slower than 16 (docs/vknet.md).
#extension GL_GOOGLE_include_directive : require
#include "dlsd_tensor.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(binding = 0) uniform samplerBuffer act_in;
// [cblock][ci4][tap 0..8][half 0..1][j 0..3]: vec4 = weights of 4 output channels for input
// channel 4*ci4+j.
layout(binding = 1) uniform samplerBuffer wts;
// [co4][0..2]: bias, BN scale, BN shift of 4 output channels.
layout(binding = 2) uniform samplerBuffer epi;
#define DLSD_OUT_BINDING 3
#include "dlsd_out.glsl"
layout(push_constant) uniform Push {
  int w, h;       // unpadded size of input and output
  int cin4;       // input texel planes
  int cout4;      // output texel planes
  int in_base;    // texel index of padded (0, 0) of plane 0
  int out_base;
  int relu_bn;    // 1: ReLU then BN scale/shift; 0: bias only
  int cb_tile;    // output-channel blocks per tile of the workgroup order (see main)
  int cb_first, cb_count;  // the output-channel blocks of this dispatch
  int out_plane0;  // output texel plane at out_base (the binding may start at a later plane)
} p;

// Accumulators of output row o: o<k>a (channels 0..3) and, with 8 channels, o<k>b (4..7) of
// pixel k.
#if DLSD_COUT == 4
#define DLSD_ZERO2(o) vec4 o##a = vec4(0);
#else
#define DLSD_ZERO2(o) vec4 o##a = vec4(0), o##b = vec4(0);
#endif
#define DLSD_ZERO_ROW(o) DLSD_ZERO2(o##0) DLSD_ZERO2(o##1) DLSD_ZERO2(o##2) DLSD_ZERO2(o##3) \
  DLSD_ZERO2(o##4) DLSD_ZERO2(o##5) DLSD_ZERO2(o##6) DLSD_ZERO2(o##7)
#define DLSD_ROW10(r, at) \
  const vec4 r##0 = texelFetch(act_in, at + 0), r##1 = texelFetch(act_in, at + 1), \
             r##2 = texelFetch(act_in, at + 2), r##3 = texelFetch(act_in, at + 3), \
             r##4 = texelFetch(act_in, at + 4), r##5 = texelFetch(act_in, at + 5), \
             r##6 = texelFetch(act_in, at + 6), r##7 = texelFetch(act_in, at + 7), \
             r##8 = texelFetch(act_in, at + 8), r##9 = texelFetch(act_in, at + 9);
#if DLSD_COUT == 4
#ifdef DLSD_CIN1
// One input channel (the first conv): only component x of the input texel is non-zero, so the
// other three products (and the weight fetches they need, removed as dead code) are skipped.
#define DLSD_FMA(acc, v) acc##a += v.x * wa0;
#else
#define DLSD_FMA(acc, v) acc##a += v.x * wa0 + v.y * wa1 + v.z * wa2 + v.w * wa3;
#endif
#else
#define DLSD_FMA(acc, v) \
  acc##a += v.x * wa0 + v.y * wa1 + v.z * wa2 + v.w * wa3; \
  acc##b += v.x * wb0 + v.y * wb1 + v.z * wb2 + v.w * wb3;
#endif
// The 8 pixels of output row `o` with input row `r` shifted by dx.
#define DLSD_ROW_D0(o, r) DLSD_FMA(o##0, r##0) DLSD_FMA(o##1, r##1) DLSD_FMA(o##2, r##2) \
  DLSD_FMA(o##3, r##3) DLSD_FMA(o##4, r##4) DLSD_FMA(o##5, r##5) DLSD_FMA(o##6, r##6) DLSD_FMA(o##7, r##7)
#define DLSD_ROW_D1(o, r) DLSD_FMA(o##0, r##1) DLSD_FMA(o##1, r##2) DLSD_FMA(o##2, r##3) \
  DLSD_FMA(o##3, r##4) DLSD_FMA(o##4, r##5) DLSD_FMA(o##5, r##6) DLSD_FMA(o##6, r##7) DLSD_FMA(o##7, r##8)
#define DLSD_ROW_D2(o, r) DLSD_FMA(o##0, r##2) DLSD_FMA(o##1, r##3) DLSD_FMA(o##2, r##4) \
  DLSD_FMA(o##3, r##5) DLSD_FMA(o##4, r##6) DLSD_FMA(o##5, r##7) DLSD_FMA(o##6, r##8) DLSD_FMA(o##7, r##9)
#define DLSD_WEIGHTS \
  const vec4 wa0 = texelFetch(wts, wb + 0), wa1 = texelFetch(wts, wb + 1); \
  const vec4 wa2 = texelFetch(wts, wb + 2), wa3 = texelFetch(wts, wb + 3); \
  const vec4 wb0 = texelFetch(wts, wb + 4), wb1 = texelFetch(wts, wb + 5); \
  const vec4 wb2 = texelFetch(wts, wb + 6), wb3 = texelFetch(wts, wb + 7); \
  wb += 8;
// Tap (dy, dx): r0 = input row y0-1+dy (for output row y0), r1 and r2 the next ones (output
// rows y0+1, y0+2); r3 is unused (call sites stay the same for every DLSD_ROWS).
#if DLSD_ROWS == 1
#define DLSD_TAP(dx, r0, r1, r2, r3) { DLSD_WEIGHTS DLSD_ROW_D##dx(q0_, r0) }
#elif DLSD_ROWS == 2
#define DLSD_TAP(dx, r0, r1, r2, r3) { DLSD_WEIGHTS DLSD_ROW_D##dx(q0_, r0) DLSD_ROW_D##dx(q1_, r1) }
#elif DLSD_ROWS == 3
#define DLSD_TAP(dx, r0, r1, r2, r3) \
  { DLSD_WEIGHTS DLSD_ROW_D##dx(q0_, r0) DLSD_ROW_D##dx(q1_, r1) DLSD_ROW_D##dx(q2_, r2) }
#else
#error "DLSD_ROWS must be 1, 2 or 3"
#endif

// Epilogue of one accumulator pair and its store (border columns: never computed here).
#if DLSD_COUT == 4
#define DLSD_EPI(acc) acc##a = p.relu_bn != 0 ? max(acc##a + bias_a, vec4(0)) * scale_a + shift_a : acc##a + bias_a;
#else
#define DLSD_EPI(acc) \
  if (p.relu_bn != 0) { \
    acc##a = max(acc##a + bias_a, vec4(0)) * scale_a + shift_a; \
    acc##b = max(acc##b + bias_b, vec4(0)) * scale_b + shift_b; \
  } else { \
    acc##a += bias_a; \
    acc##b += bias_b; \
  }
#endif
#define DLSD_STORE(k, acc, row_at) \
  if (x0 + k <= p.w) { \
    DLSD_EPI(acc) \
    DLSD_OUT(row_at + k + oa, acc##a); \
    DLSD_STORE_B(k, acc, row_at) \
  }
#if DLSD_COUT == 4
#define DLSD_STORE_B(k, acc, row_at)
#else
#define DLSD_STORE_B(k, acc, row_at) \
  if (has_b) DLSD_OUT(row_at + k + ob, acc##b);
#endif
#define DLSD_STORE_ROW(o, row_at) \
  DLSD_STORE(0, o##0, row_at) DLSD_STORE(1, o##1, row_at) DLSD_STORE(2, o##2, row_at) \
  DLSD_STORE(3, o##3, row_at) DLSD_STORE(4, o##4, row_at) DLSD_STORE(5, o##5, row_at) \
  DLSD_STORE(6, o##6, row_at) DLSD_STORE(7, o##7, row_at)

// Zeros over the padded row `y` for the columns this lane owns: its 8 pixels, plus column 0
// for the first block and column w+1 for the last.
void store_zero_row(int y, int x0, bool last, int pw, int oa, int ob, bool has_b) {
  const int at = p.out_base + y * pw;
  const int xs = x0 == 1 ? 0 : x0, xe = last ? p.w + 2 : x0 + 8;
  for (int x = xs; x < xe; ++x) {
    DLSD_OUT(at + x + oa, vec4(0));
    if (has_b) DLSD_OUT(at + x + ob, vec4(0));
  }
}

void main() {
  const int nb = (p.w + 7) / 8, ng = (p.h + DLSD_ROWS - 1) / DLSD_ROWS;
  // Workgroup order (lavapipe runs workgroups in index order): tiles of cb_tile output-channel
  // blocks; inside a tile the channel block varies fastest, so consecutive workgroups read the
  // same input pixels (cached) with the tile's weights.
  const int lsx = int(dlsd_local_size_x);
  const int npg = (nb * ng + lsx - 1) / lsx, ncb = p.cb_count;
  const int wg = int(gl_WorkGroupID.y * gl_NumWorkGroups.x + gl_WorkGroupID.x);
  if (wg >= npg * ncb) return;  // whole workgroups past the end of the 2D grid
  const int tile = wg / (p.cb_tile * npg), tile_cbs = min(p.cb_tile, ncb - tile * p.cb_tile);
  const int r = wg - tile * p.cb_tile * npg;
  const int cb = p.cb_first + tile * p.cb_tile + r % tile_cbs;
  const int i = (r / tile_cbs) * lsx + int(gl_LocalInvocationID.x);
  if (i >= nb * ng) return;
  const int xb = i % nb, g = i / nb;
  const int x0 = 1 + 8 * xb, y0 = 1 + DLSD_ROWS * g;  // padded coordinates of the first pixel
  const int pw = p.w + 2;
  const int plane = plane_size(p.w, p.h);
  const int co4a = (DLSD_COUT / 4) * cb, co4b = co4a + 1;
  const bool has_b = DLSD_COUT == 8 && co4b < p.cout4;
  const int oa = (co4a - p.out_plane0) * plane, ob = (co4b - p.out_plane0) * plane;

  // Everything below is unrolled by hand (named registers, no arrays): llvmpipe keeps
  // dynamically indexed arrays in memory, which costs a factor of several.
  DLSD_ZERO_ROW(q0_)
#if DLSD_ROWS >= 2
  DLSD_ZERO_ROW(q1_)
#endif
#if DLSD_ROWS >= 3
  DLSD_ZERO_ROW(q2_)
#endif

  const int ibase = p.in_base + (y0 - 1) * pw + x0 - 1;
#if DLSD_COUT == 4
  int wb = (cb / 2) * p.cin4 * 72 + (cb % 2) * 4;  // half cb % 2 of an 8-channel weight block
#else
  int wb = cb * p.cin4 * 72;
#endif
  for (int ci = 0; ci < p.cin4; ++ci) {
    const int ib = ibase + ci * plane;
    // Input rows y0-1 .. y0+DLSD_ROWS. Reads past the last row land in the zero border row
    // or the tensor's slack (their products only reach outputs that are not stored).
    DLSD_ROW10(i0_, ib)
    DLSD_ROW10(i1_, ib + pw)
    DLSD_ROW10(i2_, ib + 2 * pw)
    // (rows below h+1, in the last row group: row h+1 again instead of a row past the tensor)
#if DLSD_ROWS >= 2
    DLSD_ROW10(i3_, ib + min(3, p.h + 2 - y0) * pw)
#endif
#if DLSD_ROWS >= 3
    DLSD_ROW10(i4_, ib + min(4, p.h + 2 - y0) * pw)
#endif

    DLSD_TAP(0, i0_, i1_, i2_, i3_) DLSD_TAP(1, i0_, i1_, i2_, i3_) DLSD_TAP(2, i0_, i1_, i2_, i3_)
    DLSD_TAP(0, i1_, i2_, i3_, i4_) DLSD_TAP(1, i1_, i2_, i3_, i4_) DLSD_TAP(2, i1_, i2_, i3_, i4_)
    DLSD_TAP(0, i2_, i3_, i4_, i5_) DLSD_TAP(1, i2_, i3_, i4_, i5_) DLSD_TAP(2, i2_, i3_, i4_, i5_)
  }
  const vec4 bias_a = texelFetch(epi, co4a * 3), scale_a = texelFetch(epi, co4a * 3 + 1),
             shift_a = texelFetch(epi, co4a * 3 + 2);
  const vec4 bias_b = texelFetch(epi, co4b * 3), scale_b = texelFetch(epi, co4b * 3 + 1),
             shift_b = texelFetch(epi, co4b * 3 + 2);
  const int row0 = p.out_base + y0 * pw + x0;
  DLSD_STORE_ROW(q0_, row0)
#if DLSD_ROWS >= 2
  if (y0 + 1 <= p.h) {
    DLSD_STORE_ROW(q1_, row0 + pw)
  }
#endif
#if DLSD_ROWS >= 3
  if (y0 + 2 <= p.h) {
    DLSD_STORE_ROW(q2_, row0 + 2 * pw)
  }
#endif

  // Zero border: columns 0 and w+1 of the rows computed here, rows 0 and h+1 above / below.
  for (int k = 0; k < DLSD_ROWS && y0 + k <= p.h; ++k) {
    const int at = p.out_base + (y0 + k) * pw;
    if (xb == 0) {
      DLSD_OUT(at + oa, vec4(0));
      if (has_b) DLSD_OUT(at + ob, vec4(0));
    }
    if (xb == nb - 1) {
      DLSD_OUT(at + p.w + 1 + oa, vec4(0));
      if (has_b) DLSD_OUT(at + p.w + 1 + ob, vec4(0));
    }
  }
  if (y0 == 1) store_zero_row(0, x0, xb == nb - 1, pw, oa, ob, has_b);
  if (y0 + DLSD_ROWS > p.h) store_zero_row(p.h + 1, x0, xb == nb - 1, pw, oa, ob, has_b);
}
