// Vulkan device discovery: what every physical device offers, and which one a selector picks.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace dlsd::rt {

struct MemoryHeapInfo {
  VkDeviceSize size = 0;
  bool device_local = false;
  bool host_visible = false;  // some memory type of this heap is HOST_VISIBLE
};

struct DeviceLimits {
  std::array<uint32_t, 3> max_workgroup_size{};
  uint32_t max_workgroup_invocations = 0;
  std::array<uint32_t, 3> max_workgroup_count{};
  uint32_t max_push_constants_size = 0;
  uint32_t max_storage_buffer_range = 0;
  uint32_t max_texel_buffer_elements = 0;
  uint32_t max_shared_memory = 0;
  VkDeviceSize min_storage_offset_alignment = 1;
  VkDeviceSize min_texel_offset_alignment = 1;
  float timestamp_period_ns = 0;  // 0 when the compute queue has no timestamps
};

struct DeviceInfo {
  uint32_t index = 0;  // position in vkEnumeratePhysicalDevices
  std::string name;    // e.g. "llvmpipe (LLVM 15.0.6, 256 bits)"
  VkPhysicalDeviceType type = VK_PHYSICAL_DEVICE_TYPE_OTHER;
  std::string driver_name;  // e.g. "llvmpipe"
  std::string driver_info;  // e.g. "Mesa 22.3.6 (LLVM 15.0.6)"
  uint32_t api_version = 0;
  uint32_t vendor_id = 0;
  uint32_t device_id = 0;
  uint32_t subgroup_size = 0;
  uint32_t driver_version = 0;  // VkPhysicalDeviceProperties::driverVersion (vendor encoding)
  // storageBuffer16BitAccess and RGBA16F uniform texel buffers: fp16 activations and weights.
  bool storage_16bit = false;
  std::vector<MemoryHeapInfo> heaps;
  bool unified_memory = false;  // every device-local heap is also host visible
  bool has_compute_queue = false;
  // VK_EXT_calibrated_timestamps with the device and CLOCK_MONOTONIC domains, enabled by Context
  // (GPU timestamps are then placed exactly on the host clock; set by Context only).
  bool calibrated_timestamps = false;
  DeviceLimits limits;

  // A software (CPU) implementation such as lavapipe/llvmpipe or SwiftShader.
  bool is_cpu() const { return type == VK_PHYSICAL_DEVICE_TYPE_CPU; }
  std::string type_name() const;   // "discrete GPU", "integrated GPU", "virtual GPU", "CPU", "other"
  std::string api_string() const;  // "1.3.230"
};

// Default preference: discrete GPU > integrated > virtual > CPU > other; ties keep the
// enumeration order. Devices without a compute queue are never chosen.
int type_rank(VkPhysicalDeviceType type);

// Picks a device: an empty selector takes the best by type_rank(); a selector made only of
// digits is an index; anything else is a case-insensitive substring of the device name (the
// best-ranked match wins). Throws dlsd::Error(Device) naming the selector and listing the
// available devices when nothing matches.
const DeviceInfo& select_device(const std::vector<DeviceInfo>& devices, const std::string& selector);

// Every physical device of a fresh headless instance (no validation layers).
std::vector<DeviceInfo> list_devices();

// Fills a DeviceInfo from a physical device (used by list_devices and by Context).
DeviceInfo query_device(VkPhysicalDevice pd, uint32_t index);

// One human-readable block per device for `deeplsd devices`.
std::string describe(const DeviceInfo& d);

}  // namespace dlsd::rt
