// Kernel: one compute pipeline = SPIR-V + specialization constants + a push-constant block +
// a fixed list of descriptor bindings (set 0, bindings 0..n-1).
//
// Shader conventions (docs/runtime.md): the workgroup size comes from specialization
// constants 0, 1, 2 (`layout(local_size_x_id = 0, local_size_y_id = 1, local_size_z_id = 2) in;`),
// user constants use ids >= 3, and the push-constant block is mirrored by one C++ struct
// whose size is checked with static_assert next to the shader's host code.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <bit>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "dlsd/runtime/context.hpp"
#include "dlsd/runtime/handle.hpp"

namespace dlsd::rt {

enum class Binding {
  StorageBuffer,       // buffer / readonly buffer  (BufferRange)
  UniformTexelBuffer,  // samplerBuffer, texelFetch (TexelView)
  StorageTexelBuffer,  // imageBuffer, imageLoad/imageStore (TexelView)
};

struct SpecConstant {
  uint32_t id = 0;
  uint32_t bits = 0;  // the 32-bit value (int, uint, float or bool)
  static SpecConstant u32(uint32_t id, uint32_t v) { return {id, v}; }
  static SpecConstant i32(uint32_t id, int32_t v) { return {id, std::bit_cast<uint32_t>(v)}; }
  static SpecConstant f32(uint32_t id, float v) { return {id, std::bit_cast<uint32_t>(v)}; }
};

struct KernelDesc {
  std::string name;                              // shown in errors, timings and validation messages
  std::vector<Binding> bindings;                 // binding i of set 0
  uint32_t push_size = 0;                        // bytes of the push-constant block (0 = none)
  std::array<uint32_t, 3> local_size{64, 1, 1};  // spec constants 0, 1, 2
  std::vector<SpecConstant> spec;                // ids >= 3
};

// Structural check of a SPIR-V blob (magic, header, instruction word counts). Throws
// dlsd::Error(Internal) "invalid SPIR-V for kernel '<name>': ..." on failure. Done before
// vkCreateShaderModule because drivers may crash on malformed modules instead of failing.
void validate_spirv(std::span<const uint32_t> code, const std::string& name);

class Kernel {
 public:
  Kernel() = default;
  Kernel(const Context& ctx, std::span<const uint32_t> spirv, KernelDesc desc);
  Kernel(Kernel&&) noexcept = default;
  Kernel& operator=(Kernel&& o) noexcept;
  ~Kernel();

  const KernelDesc& desc() const { return desc_; }
  VkPipeline pipeline() const { return pipeline_.get(); }
  VkPipelineLayout layout() const { return layout_.get(); }
  VkDescriptorSetLayout set_layout() const { return set_layout_.get(); }

  // Workgroups needed to cover `n` items per axis with this kernel's local size
  // (ceil(n / local), at least 1).
  std::array<uint32_t, 3> groups_for(uint32_t nx, uint32_t ny = 1, uint32_t nz = 1) const;

 private:
  // Reverse destruction order: pipeline, layouts, module, then the device reference.
  std::shared_ptr<detail::DeviceCore> core_;
  KernelDesc desc_;
  UniqueShaderModule module_;
  UniqueSetLayout set_layout_;
  UniquePipelineLayout layout_;
  UniquePipeline pipeline_;
};

}  // namespace dlsd::rt
