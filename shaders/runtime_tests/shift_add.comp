#version 450
// dst[i] = src[(i + 1) % n] + 1: a chain of these between two buffers depends on every
// element of the previous step, so a missing barrier is a read-after-write hazard.
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(std430, binding = 0) readonly buffer S { uint src[]; };
layout(std430, binding = 1) writeonly buffer D { uint dst[]; };
layout(push_constant) uniform Push { uint n; } p;
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= p.n) return;
  dst[i] = src[(i + 1u) % p.n] + 1u;
}
