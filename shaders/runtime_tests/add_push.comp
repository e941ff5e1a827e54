#version 450
// y[i] = x[i] * p.scale + p.offset for i < p.count (tests push constants and bounds).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(std430, binding = 0) readonly buffer X { float x[]; };
layout(std430, binding = 1) writeonly buffer Y { float y[]; };
layout(push_constant) uniform Push {
  uint count;
  float scale;
  float offset;
} p;
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= p.count) return;
  y[i] = x[i] * p.scale + p.offset;
}
