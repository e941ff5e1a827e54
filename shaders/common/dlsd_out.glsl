#ifndef DLSD_OUT_GLSL
#define DLSD_OUT_GLSL
// Output of a shader: a storage buffer of vec4 when DLSD_SSBO_OUT is defined (the fast path on
// llvmpipe, where imageStore is slow), else the storage texel buffer (for tensors larger than
// maxStorageBufferRange). Define DLSD_OUT_BINDING first; write with DLSD_OUT(texel, value).
// DLSD_FP16 (storage buffer only): the tensor holds RGBA16F texels (8 bytes), written as two
// packHalf2x16 words and read back by texelFetch through an R16G16B16A16_SFLOAT view; the
// arithmetic stays fp32 (docs/vknet.md "fp16 storage").
#ifdef DLSD_SSBO_OUT
#ifdef DLSD_FP16
layout(std430, binding = DLSD_OUT_BINDING) writeonly buffer ActOut { uvec2 act_out_d[]; };
uvec2 dlsd_half4(vec4 v) { return uvec2(packHalf2x16(v.xy), packHalf2x16(v.zw)); }
#define DLSD_OUT(i, v) act_out_d[i] = dlsd_half4(v)
#else
layout(std430, binding = DLSD_OUT_BINDING) writeonly buffer ActOut { vec4 act_out_d[]; };
#define DLSD_OUT(i, v) act_out_d[i] = v
#endif
#else
#ifdef DLSD_FP16
#error "fp16 tensors are written through storage buffers only"
#endif
layout(binding = DLSD_OUT_BINDING, rgba32f) uniform writeonly imageBuffer act_out;
#define DLSD_OUT(i, v) imageStore(act_out, i, v)
#endif
#endif
