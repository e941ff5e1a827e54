#version 450
// Reads RGBA32F texels with texelFetch (uniform texel buffer) and writes them doubled with
// imageStore (storage texel buffer): the load/store path of the UNet shaders.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(binding = 0) uniform samplerBuffer src;
layout(binding = 1, rgba32f) uniform writeonly imageBuffer dst;
layout(push_constant) uniform Push { uint n; } p;
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= p.n) return;
  imageStore(dst, int(i), 2.0 * texelFetch(src, int(i)));
}
