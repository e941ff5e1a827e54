#include "dlsd/runtime/kernel.hpp"

#include <algorithm>

#include "core.hpp"
#include "dlsd/error.hpp"
#include "dlsd/runtime/vk_check.hpp"

namespace dlsd::rt {

void validate_spirv(std::span<const uint32_t> code, const std::string& name) {
  auto bad = [&](const std::string& why) {
    fail(ErrorKind::Internal, "invalid SPIR-V for kernel '" + name + "': " + why);
  };
  if (code.size() < 5) bad("only " + std::to_string(code.size()) + " words (a header has 5)");
  if (code[0] != 0x07230203u) bad("bad magic number " + std::to_string(code[0]) + " (expected 0x07230203)");
  const uint32_t version = code[1];
  if ((version >> 16) != 1 || ((version >> 8) & 0xff) > 6)
    bad("unsupported version word " + std::to_string(version));
  if (code[3] == 0) bad("id bound is 0");
  // Walk the instruction stream: each instruction starts with (word count << 16 | opcode).
  size_t i = 5;
  bool has_entry = false;
  while (i < code.size()) {
    const uint32_t count = code[i] >> 16;
    const uint32_t opcode = code[i] & 0xffff;
    if (count == 0) bad("instruction at word " + std::to_string(i) + " has word count 0");
    if (i + count > code.size())
      bad("instruction at word " + std::to_string(i) + " runs past the end (truncated?)");
    if (opcode == 15) has_entry = true;  // OpEntryPoint
    i += count;
  }
  if (!has_entry) bad("no OpEntryPoint");
}

Kernel::Kernel(const Context& ctx, std::span<const uint32_t> spirv, KernelDesc desc)
    : core_(ctx.core()), desc_(std::move(desc)) {
  const std::string& name = desc_.name;
  validate_spirv(spirv, name);
  const auto& lim = ctx.info().limits;
  const auto& ls = desc_.local_size;
  for (int a = 0; a < 3; ++a)
    if (ls[a] == 0 || ls[a] > lim.max_workgroup_size[a])
      fail(ErrorKind::Internal, "kernel '" + name + "': local size " + std::to_string(ls[a]) + " on axis " +
                                    std::to_string(a) + " outside [1, " +
                                    std::to_string(lim.max_workgroup_size[a]) + "]");
  if (static_cast<uint64_t>(ls[0]) * ls[1] * ls[2] > lim.max_workgroup_invocations)
    fail(ErrorKind::Internal, "kernel '" + name + "': workgroup of " + std::to_string(ls[0] * ls[1] * ls[2]) +
                                  " invocations exceeds the device limit " +
                                  std::to_string(lim.max_workgroup_invocations));
  if (desc_.push_size > lim.max_push_constants_size || desc_.push_size % 4)
    fail(ErrorKind::Internal,
         "kernel '" + name + "': push-constant block of " + std::to_string(desc_.push_size) +
             " bytes (must be a multiple of 4 and <= " + std::to_string(lim.max_push_constants_size) + ")");
  for (const auto& s : desc_.spec)
    if (s.id < 3)
      fail(ErrorKind::Internal, "kernel '" + name + "': specialization constant id " + std::to_string(s.id) +
                                    " is reserved for the local size (use ids >= 3)");

  VkDevice dev = ctx.device();
  auto mci = vk_struct<VkShaderModuleCreateInfo>(VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO);
  mci.codeSize = spirv.size_bytes();
  mci.pCode = spirv.data();
  VkShaderModule mod = VK_NULL_HANDLE;
  check(vkCreateShaderModule(dev, &mci, nullptr, &mod), "vkCreateShaderModule");
  module_ = UniqueShaderModule(dev, mod);

  std::vector<VkDescriptorSetLayoutBinding> binds;
  for (uint32_t b = 0; b < desc_.bindings.size(); ++b) {
    VkDescriptorSetLayoutBinding lb{};
    lb.binding = b;
    lb.descriptorCount = 1;
    lb.stageFlags = VK_SHADER_STAGE_COMPUTE_BIT;
    switch (desc_.bindings[b]) {
      case Binding::StorageBuffer:
        lb.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        break;
      case Binding::UniformTexelBuffer:
        lb.descriptorType = VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER;
        break;
      case Binding::StorageTexelBuffer:
        lb.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER;
        break;
    }
    binds.push_back(lb);
  }
  auto sci = vk_struct<VkDescriptorSetLayoutCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
  sci.bindingCount = static_cast<uint32_t>(binds.size());
  sci.pBindings = binds.data();
  VkDescriptorSetLayout sl = VK_NULL_HANDLE;
  check(vkCreateDescriptorSetLayout(dev, &sci, nullptr, &sl), "vkCreateDescriptorSetLayout");
  set_layout_ = UniqueSetLayout(dev, sl);

  VkPushConstantRange range{VK_SHADER_STAGE_COMPUTE_BIT, 0, desc_.push_size};
  auto lci = vk_struct<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
  lci.setLayoutCount = 1;
  lci.pSetLayouts = &sl;
  lci.pushConstantRangeCount = desc_.push_size ? 1 : 0;
  lci.pPushConstantRanges = &range;
  VkPipelineLayout pl = VK_NULL_HANDLE;
  check(vkCreatePipelineLayout(dev, &lci, nullptr, &pl), "vkCreatePipelineLayout");
  layout_ = UniquePipelineLayout(dev, pl);

  std::vector<uint32_t> values;
  std::vector<VkSpecializationMapEntry> entries;
  auto add = [&](uint32_t id, uint32_t bits) {
    entries.push_back({id, static_cast<uint32_t>(values.size() * 4), 4});
    values.push_back(bits);
  };
  for (uint32_t a = 0; a < 3; ++a) add(a, ls[a]);
  for (const auto& s : desc_.spec) add(s.id, s.bits);
  VkSpecializationInfo spec{};
  spec.mapEntryCount = static_cast<uint32_t>(entries.size());
  spec.pMapEntries = entries.data();
  spec.dataSize = values.size() * 4;
  spec.pData = values.data();

  auto pci = vk_struct<VkComputePipelineCreateInfo>(VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO);
  pci.stage.sType = VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO;
  pci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  pci.stage.module = mod;
  pci.stage.pName = "main";
  pci.stage.pSpecializationInfo = &spec;
  pci.layout = pl;
  VkPipeline p = VK_NULL_HANDLE;
  check(vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &pci, nullptr, &p), "vkCreateComputePipelines");
  pipeline_ = UniquePipeline(dev, p);
  if (!name.empty()) ctx.set_name(VK_OBJECT_TYPE_PIPELINE, reinterpret_cast<uint64_t>(p), name);
}

Kernel& Kernel::operator=(Kernel&& o) noexcept {
  Kernel old(std::move(o));
  std::swap(core_, old.core_);
  std::swap(desc_, old.desc_);
  std::swap(module_, old.module_);
  std::swap(set_layout_, old.set_layout_);
  std::swap(layout_, old.layout_);
  std::swap(pipeline_, old.pipeline_);
  return *this;
}

Kernel::~Kernel() = default;

std::array<uint32_t, 3> Kernel::groups_for(uint32_t nx, uint32_t ny, uint32_t nz) const {
  const auto& l = desc_.local_size;
  auto up = [](uint32_t n, uint32_t d) { return std::max<uint32_t>(1, (n + d - 1) / d); };
  return {up(nx, l[0]), up(ny, l[1]), up(nz, l[2])};
}

}  // namespace dlsd::rt
