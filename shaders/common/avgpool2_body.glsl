// Body of shaders/unet/avgpool2.comp and avgpool2_s.comp (DLSD_SSBO_OUT: output as a storage buffer).
// AvgPool2d(2, 2), floor, no padding (facts 1.2): one invocation per padded output texel,
// dispatched as (column, row, texel plane) (no integer divisions: scalar on llvmpipe).
#include "dlsd_tensor.glsl"

layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(binding = 0) uniform samplerBuffer act_in;
#define DLSD_OUT_BINDING 1
#include "dlsd_out.glsl"
layout(push_constant) uniform Push {
  int wi, hi, wo, ho, c4, in_base, out_base;
} p;

void main() {
  const int pwo = p.wo + 2, planeo = plane_size(p.wo, p.ho);
  const int x = int(gl_GlobalInvocationID.x), y = int(gl_GlobalInvocationID.y), c = int(gl_GlobalInvocationID.z);
  if (x >= pwo || y >= p.ho + 2) return;
  const int idx = c * planeo + y * pwo + x;
  vec4 v = vec4(0);
  if (!is_border(x, y, p.wo, p.ho)) {
    const int pwi = p.wi + 2;
    const int i = p.in_base + c * plane_size(p.wi, p.hi) + (2 * y - 1) * pwi + (2 * x - 1);
    v = (texelFetch(act_in, i) + texelFetch(act_in, i + 1) + texelFetch(act_in, i + pwi) +
         texelFetch(act_in, i + pwi + 1)) * 0.25;
  }
  DLSD_OUT(p.out_base + idx, v);
}
