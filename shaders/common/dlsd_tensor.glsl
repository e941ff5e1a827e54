// Activation layout of the UNet shaders (docs/vknet.md): a tensor of C channels at H x W is
// ceil(C/4) planes of RGBA32F texels (4 channels per texel), each plane (H+2) x (W+2) with a
// one-texel zero border, so 3x3 taps need no bounds checks. Texel (c4, y, x) of the padded
// plane lives at base + c4 * (H+2)*(W+2) + y * (W+2) + x; `base` skips a small slack region
// that absorbs the over-reads of the last lanes of a row.
#ifndef DLSD_TENSOR_GLSL
#define DLSD_TENSOR_GLSL

int plane_size(int w, int h) { return (w + 2) * (h + 2); }
bool is_border(int x, int y, int w, int h) { return x == 0 || y == 0 || x == w + 1 || y == h + 1; }

// Flat invocation index of a 1D job dispatched as a 2D grid (workgroup counts are limited to
// 65535 per axis): see linear_groups() in src/vknet/ops.cpp. The row length is read from the
// specialization constant 0 (the one local_size_x_id = 0 names) rather than gl_WorkGroupSize:
// with Debian 12's glslang + Mesa, gl_WorkGroupSize kept its unspecialized default (1) in this
// expression, so every row after the first overwrote the first (wrong fields above ~2M texels).
layout(constant_id = 0) const uint dlsd_local_size_x = 1u;
int linear_index() {
  return int(gl_GlobalInvocationID.y * gl_NumWorkGroups.x * dlsd_local_size_x + gl_GlobalInvocationID.x);
}

#endif
