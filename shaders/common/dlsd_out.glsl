#ifndef DLSD_OUT_GLSL
#define DLSD_OUT_GLSL
// Output of a shader: a storage buffer of vec4 when DLSD_SSBO_OUT is defined (the fast path on
// llvmpipe, where imageStore is slow), else the storage texel buffer (for tensors larger than
// maxStorageBufferRange). Define DLSD_OUT_BINDING first; write with DLSD_OUT(texel, value).
#ifdef DLSD_SSBO_OUT
layout(std430, binding = DLSD_OUT_BINDING) writeonly buffer ActOut { vec4 act_out_d[]; };
#define DLSD_OUT(i, v) act_out_d[i] = v
#else
layout(binding = DLSD_OUT_BINDING, rgba32f) uniform writeonly imageBuffer act_out;
#define DLSD_OUT(i, v) imageStore(act_out, i, v)
#endif
#endif
