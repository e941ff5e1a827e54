#include "dlsd/runtime/device.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "core.hpp"
#include "dlsd/error.hpp"
#include "dlsd/runtime/vk_check.hpp"

namespace dlsd::rt {

std::string DeviceInfo::type_name() const {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return "discrete GPU";
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return "integrated GPU";
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return "virtual GPU";
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return "CPU";
    default:
      return "other";
  }
}

std::string DeviceInfo::api_string() const {
  return std::to_string(VK_API_VERSION_MAJOR(api_version)) + "." +
         std::to_string(VK_API_VERSION_MINOR(api_version)) + "." +
         std::to_string(VK_API_VERSION_PATCH(api_version));
}

int type_rank(VkPhysicalDeviceType type) {
  switch (type) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU:
      return 0;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU:
      return 1;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU:
      return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU:
      return 3;
    default:
      return 4;
  }
}

DeviceInfo query_device(VkPhysicalDevice pd, uint32_t index) {
  DeviceInfo d;
  d.index = index;
  VkPhysicalDeviceProperties base{};
  vkGetPhysicalDeviceProperties(pd, &base);
  d.api_version = base.apiVersion;
  auto subgroup =
      vk_struct<VkPhysicalDeviceSubgroupProperties>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_SUBGROUP_PROPERTIES);
  auto driver =
      vk_struct<VkPhysicalDeviceDriverProperties>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_DRIVER_PROPERTIES);
  auto props = vk_struct<VkPhysicalDeviceProperties2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_PROPERTIES_2);
  props.pNext = &subgroup;
  // Driver properties are core in 1.2; older devices only report the subgroup block.
  if (base.apiVersion >= VK_API_VERSION_1_2) subgroup.pNext = &driver;
  vkGetPhysicalDeviceProperties2(pd, &props);
  const VkPhysicalDeviceProperties& p = props.properties;
  d.name = p.deviceName;
  d.type = p.deviceType;
  d.vendor_id = p.vendorID;
  d.device_id = p.deviceID;
  d.subgroup_size = subgroup.subgroupSize;
  d.driver_version = p.driverVersion;
  if (base.apiVersion >= VK_API_VERSION_1_1) {
    auto s16 = vk_struct<VkPhysicalDevice16BitStorageFeatures>(
        VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_16BIT_STORAGE_FEATURES);
    auto f2 = vk_struct<VkPhysicalDeviceFeatures2>(VK_STRUCTURE_TYPE_PHYSICAL_DEVICE_FEATURES_2);
    f2.pNext = &s16;
    vkGetPhysicalDeviceFeatures2(pd, &f2);
    VkFormatProperties fp{};
    vkGetPhysicalDeviceFormatProperties(pd, VK_FORMAT_R16G16B16A16_SFLOAT, &fp);
    // fp16 tensors are read through RGBA16F uniform texel views (and written as packed words).
    d.storage_16bit = s16.storageBuffer16BitAccess == VK_TRUE &&
                      (fp.bufferFeatures & VK_FORMAT_FEATURE_UNIFORM_TEXEL_BUFFER_BIT) != 0;
  }
  if (base.apiVersion >= VK_API_VERSION_1_2) {
    d.driver_name = driver.driverName;
    d.driver_info = driver.driverInfo;
  }
  const VkPhysicalDeviceLimits& l = p.limits;
  for (int i = 0; i < 3; ++i) {
    d.limits.max_workgroup_size[i] = l.maxComputeWorkGroupSize[i];
    d.limits.max_workgroup_count[i] = l.maxComputeWorkGroupCount[i];
  }
  d.limits.max_workgroup_invocations = l.maxComputeWorkGroupInvocations;
  d.limits.max_push_constants_size = l.maxPushConstantsSize;
  d.limits.max_storage_buffer_range = l.maxStorageBufferRange;
  d.limits.max_texel_buffer_elements = l.maxTexelBufferElements;
  d.limits.max_shared_memory = l.maxComputeSharedMemorySize;
  d.limits.min_storage_offset_alignment = l.minStorageBufferOffsetAlignment;
  d.limits.min_texel_offset_alignment = l.minTexelBufferOffsetAlignment;

  uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> queues(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(pd, &nq, queues.data());
  for (const auto& q : queues) {
    if (q.queueFlags & VK_QUEUE_COMPUTE_BIT) {
      d.has_compute_queue = true;
      if (q.timestampValidBits > 0) d.limits.timestamp_period_ns = l.timestampPeriod;
      break;
    }
  }

  VkPhysicalDeviceMemoryProperties mem{};
  vkGetPhysicalDeviceMemoryProperties(pd, &mem);
  d.heaps.resize(mem.memoryHeapCount);
  for (uint32_t h = 0; h < mem.memoryHeapCount; ++h) {
    d.heaps[h].size = mem.memoryHeaps[h].size;
    d.heaps[h].device_local = mem.memoryHeaps[h].flags & VK_MEMORY_HEAP_DEVICE_LOCAL_BIT;
  }
  for (uint32_t t = 0; t < mem.memoryTypeCount; ++t)
    if (mem.memoryTypes[t].propertyFlags & VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT)
      d.heaps[mem.memoryTypes[t].heapIndex].host_visible = true;
  d.unified_memory = std::all_of(d.heaps.begin(), d.heaps.end(),
                                 [](const MemoryHeapInfo& h) { return !h.device_local || h.host_visible; });
  return d;
}

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string available(const std::vector<DeviceInfo>& devices) {
  if (devices.empty()) return "no Vulkan device is available";
  std::string s = "available:";
  for (const auto& d : devices) s += " [" + std::to_string(d.index) + "] " + d.name + ";";
  s.pop_back();
  return s;
}

}  // namespace

const DeviceInfo& select_device(const std::vector<DeviceInfo>& devices, const std::string& selector) {
  if (devices.empty())
    fail(ErrorKind::Device,
         "no Vulkan device found (install mesa-vulkan-drivers for lavapipe, or check "
         "VK_ICD_FILENAMES)");
  const DeviceInfo* best = nullptr;
  const bool by_index = !selector.empty() && std::all_of(selector.begin(), selector.end(), [](char c) {
    return std::isdigit(static_cast<unsigned char>(c));
  });
  if (by_index) {
    const unsigned long idx = std::stoul(selector);
    for (const auto& d : devices)
      if (d.index == idx) best = &d;
    if (!best)
      fail(ErrorKind::Device, "device index " + selector + " does not exist (" + available(devices) + ")");
    if (!best->has_compute_queue)
      fail(ErrorKind::Device, "device " + selector + " (" + best->name + ") has no compute queue");
    return *best;
  }
  const std::string needle = lower(selector);
  for (const auto& d : devices) {
    if (!d.has_compute_queue) continue;
    if (!needle.empty() && lower(d.name).find(needle) == std::string::npos) continue;
    if (!best || type_rank(d.type) < type_rank(best->type)) best = &d;
  }
  if (!best) {
    if (selector.empty())
      fail(ErrorKind::Device, "no Vulkan device has a compute queue (" + available(devices) + ")");
    fail(ErrorKind::Device, "no Vulkan device name contains '" + selector + "' (" + available(devices) + ")");
  }
  return *best;
}

std::vector<DeviceInfo> list_devices() {
  detail::InstanceOwner inst;
  bool on = false;
  detail::create_instance(inst, false, false, nullptr, &on);
  uint32_t n = 0;
  check(vkEnumeratePhysicalDevices(inst.instance, &n, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> pds(n);
  check(vkEnumeratePhysicalDevices(inst.instance, &n, pds.data()), "vkEnumeratePhysicalDevices");
  std::vector<DeviceInfo> out;
  for (uint32_t i = 0; i < n; ++i) out.push_back(query_device(pds[i], i));
  return out;
}

std::string describe(const DeviceInfo& d) {
  std::ostringstream o;
  const double gib = 1024.0 * 1024.0 * 1024.0;
  o << "[" << d.index << "] " << d.name << "\n"
    << "    type: " << d.type_name() << (d.is_cpu() ? " (software implementation on the CPU)" : "")
    << ", Vulkan " << d.api_string() << ", vendor 0x" << std::hex << d.vendor_id << " device 0x"
    << d.device_id << std::dec << "\n"
    << "    driver: " << (d.driver_name.empty() ? "?" : d.driver_name)
    << (d.driver_info.empty() ? "" : " (" + d.driver_info + ")") << "\n"
    << "    memory:";
  for (size_t h = 0; h < d.heaps.size(); ++h) {
    o << (h ? "," : "") << " heap " << h << " " << static_cast<double>(d.heaps[h].size) / gib << " GiB";
    if (d.heaps[h].device_local) o << " device-local";
    if (d.heaps[h].host_visible) o << " host-visible";
  }
  o << (d.unified_memory ? " (unified)" : "") << "\n"
    << "    subgroup size: " << d.subgroup_size << ", compute queue: " << (d.has_compute_queue ? "yes" : "no")
    << ", timestamps: " << (d.limits.timestamp_period_ns > 0 ? "yes" : "no")
    << ", 16-bit storage: " << (d.storage_16bit ? "yes" : "no") << "\n";
  const auto& l = d.limits;
  o << "    limits: workgroup size " << l.max_workgroup_size[0] << "x" << l.max_workgroup_size[1] << "x"
    << l.max_workgroup_size[2] << " (" << l.max_workgroup_invocations << " invocations), workgroup count "
    << l.max_workgroup_count[0] << "x" << l.max_workgroup_count[1] << "x" << l.max_workgroup_count[2]
    << ", push constants " << l.max_push_constants_size << " B, shared memory " << l.max_shared_memory
    << " B, storage range " << l.max_storage_buffer_range << " B, texel buffer "
    << l.max_texel_buffer_elements << " texels\n";
  return o.str();
}

}  // namespace dlsd::rt
