// Internal: the object that owns the instance, the messenger and the device (see context.hpp).
#pragma once

#include <vulkan/vulkan.h>

#include <cstdint>
#include <memory>

#include "dlsd/runtime/context.hpp"
#include "dlsd/runtime/handle.hpp"

namespace dlsd::rt::detail {

// Owns VkInstance (destroyed last) and the debug messenger.
struct InstanceOwner {
  VkInstance instance = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  PFN_vkSetDebugUtilsObjectNameEXT set_name = nullptr;
  std::shared_ptr<ValidationLog> log;  // outlives the messenger (declared before it is used)
  InstanceOwner() = default;
  InstanceOwner(const InstanceOwner&) = delete;
  InstanceOwner& operator=(const InstanceOwner&) = delete;
  ~InstanceOwner();
};

// Owns VkDevice; destroyed before the instance because it is declared after it.
struct DeviceOwner {
  VkDevice device = VK_NULL_HANDLE;
  DeviceOwner() = default;
  DeviceOwner(const DeviceOwner&) = delete;
  DeviceOwner& operator=(const DeviceOwner&) = delete;
  ~DeviceOwner();
};

struct DeviceCore {
  InstanceOwner inst;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  DeviceInfo info;
  VkPhysicalDeviceMemoryProperties memory{};
  DeviceOwner dev;
  VkQueue queue = VK_NULL_HANDLE;
  uint32_t queue_family = 0;
  bool validation = false;
  bool force_staging = false;
  // Host/device clock correlation of GPU timestamps (CommandList::timings): the calibration
  // entry point where enabled, else the estimate host ns - device ns (INT64_MIN: none yet).
  PFN_vkGetCalibratedTimestampsEXT calibrate = nullptr;
  int64_t clock_offset_ns = INT64_MIN;
  UniqueCommandPool one_shot_pool;  // declared after dev: destroyed before the device
  UniqueFence one_shot_fence;
};

// The instance creation shared by list_devices() and Context.
void create_instance(InstanceOwner& out, bool validation, bool sync_validation,
                     std::shared_ptr<ValidationLog> log, bool* validation_on);

}  // namespace dlsd::rt::detail
