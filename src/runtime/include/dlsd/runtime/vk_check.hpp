// The one error path of the runtime: every failed Vulkan call becomes
// dlsd::Error(ErrorKind::Device, "<call> failed: VK_ERROR_...").
#pragma once

#include <vulkan/vulkan.h>

#include <string>

namespace dlsd::rt {

// "VK_ERROR_OUT_OF_DEVICE_MEMORY", "VK_SUCCESS", ... ("VkResult(<n>)" for unknown codes).
std::string result_name(VkResult r);

// Throws dlsd::Error(Device, "<call> failed: <result_name>") unless r == VK_SUCCESS.
void check(VkResult r, const char* call);

// A zero-initialized Vulkan struct with its sType set.
template <typename T>
T vk_struct(VkStructureType type) {
  T t{};
  t.sType = type;
  return t;
}

}  // namespace dlsd::rt
