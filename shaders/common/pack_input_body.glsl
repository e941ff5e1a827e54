// Body of shaders/unet/pack_input.comp and pack_input_s.comp (DLSD_SSBO_OUT: output as a storage buffer).
// Grayscale image (floats, row-major H x W) -> padded 1-plane tensor (value, 0, 0, 0).
#include "dlsd_tensor.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(std430, binding = 0) readonly buffer Img { float img[]; };
#define DLSD_OUT_BINDING 1
#include "dlsd_out.glsl"
layout(push_constant) uniform Push { int w, h, out_base; } p;

void main() {
  const int pw = p.w + 2;
  const int idx = linear_index();
  if (idx >= plane_size(p.w, p.h)) return;
  const int y = idx / pw, x = idx - y * pw;
  const float v = is_border(x, y, p.w, p.h) ? 0.0 : img[(y - 1) * p.w + (x - 1)];
  DLSD_OUT(p.out_base + idx, vec4(v, 0, 0, 0));
}
