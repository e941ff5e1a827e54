#version 450
// y[i] = MUL * i + ADD (+ 1000 when FLAG) for i < COUNT: every value comes from
// specialization constants (ids >= 3; 0..2 are the local size).
layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;
layout(constant_id = 3) const uint COUNT = 1;
layout(constant_id = 4) const int MUL = 1;
layout(constant_id = 5) const float ADD = 0.0;
layout(constant_id = 6) const bool FLAG = false;
layout(std430, binding = 0) writeonly buffer Y { float y[]; };
void main() {
  uint i = gl_GlobalInvocationID.x;
  if (i >= COUNT) return;
  y[i] = float(MUL * int(i)) + ADD + (FLAG ? 1000.0 : 0.0);
}
