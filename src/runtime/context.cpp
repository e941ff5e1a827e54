#include "dlsd/runtime/context.hpp"

#include <cstring>

#include "core.hpp"
#include "dlsd/error.hpp"
#include "dlsd/log.hpp"
#include "dlsd/runtime/vk_check.hpp"

namespace dlsd::rt {

void ValidationLog::add(std::string msg) {
  std::lock_guard<std::mutex> lock(mu_);
  messages_.push_back(std::move(msg));
}
std::vector<std::string> ValidationLog::messages() const {
  std::lock_guard<std::mutex> lock(mu_);
  return messages_;
}
void ValidationLog::clear() {
  std::lock_guard<std::mutex> lock(mu_);
  messages_.clear();
}
bool ValidationLog::empty() const {
  std::lock_guard<std::mutex> lock(mu_);
  return messages_.empty();
}

namespace detail {

InstanceOwner::~InstanceOwner() {
  if (messenger != VK_NULL_HANDLE) {
    auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
    if (destroy) destroy(instance, messenger, nullptr);
  }
  if (instance != VK_NULL_HANDLE) vkDestroyInstance(instance, nullptr);
}

DeviceOwner::~DeviceOwner() {
  if (device != VK_NULL_HANDLE) {
    vkDeviceWaitIdle(device);
    vkDestroyDevice(device, nullptr);
  }
}

namespace {

VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                          VkDebugUtilsMessageTypeFlagsEXT types,
                                          const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  const bool is_error = severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  std::string msg = std::string(is_error ? "validation error: " : "validation warning: ") +
                    (data->pMessageIdName ? data->pMessageIdName : "") + ": " +
                    (data->pMessage ? data->pMessage : "");
  auto* log = static_cast<ValidationLog*>(user);
  const bool counts = types & (VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                               VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT);
  if (log && counts)
    log->add(std::move(msg));
  else if (counts || is_error)
    log_message(is_error ? LogLevel::Warning : LogLevel::Info, "dlsd vulkan " + msg);
  return VK_FALSE;
}

// VK_EXT_calibrated_timestamps with both the device's and CLOCK_MONOTONIC's time domains
// (std::chrono::steady_clock reads CLOCK_MONOTONIC on Linux).
bool has_monotonic_calibration(VkInstance instance, VkPhysicalDevice pd) {
  uint32_t n = 0;
  if (vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> ext(n);
  if (vkEnumerateDeviceExtensionProperties(pd, nullptr, &n, ext.data()) != VK_SUCCESS) return false;
  bool found = false;
  for (const auto& e : ext)
    found = found || std::strcmp(e.extensionName, VK_EXT_CALIBRATED_TIMESTAMPS_EXTENSION_NAME) == 0;
  auto domains_of = reinterpret_cast<PFN_vkGetPhysicalDeviceCalibrateableTimeDomainsEXT>(
      vkGetInstanceProcAddr(instance, "vkGetPhysicalDeviceCalibrateableTimeDomainsEXT"));
  if (!found || !domains_of) return false;
  uint32_t nd = 0;
  if (domains_of(pd, &nd, nullptr) != VK_SUCCESS) return false;
  std::vector<VkTimeDomainEXT> domains(nd);
  if (domains_of(pd, &nd, domains.data()) != VK_SUCCESS) return false;
  bool device = false, monotonic = false;
  for (auto d : domains) {
    device = device || d == VK_TIME_DOMAIN_DEVICE_EXT;
    monotonic = monotonic || d == VK_TIME_DOMAIN_CLOCK_MONOTONIC_EXT;
  }
  return device && monotonic;
}

bool has_layer(const char* name) {
  uint32_t n = 0;
  if (vkEnumerateInstanceLayerProperties(&n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> layers(n);
  if (vkEnumerateInstanceLayerProperties(&n, layers.data()) != VK_SUCCESS) return false;
  for (const auto& l : layers)
    if (std::strcmp(l.layerName, name) == 0) return true;
  return false;
}

bool has_instance_extension(const char* name) {
  uint32_t n = 0;
  if (vkEnumerateInstanceExtensionProperties(nullptr, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> ext(n);
  if (vkEnumerateInstanceExtensionProperties(nullptr, &n, ext.data()) != VK_SUCCESS) return false;
  for (const auto& e : ext)
    if (std::strcmp(e.extensionName, name) == 0) return true;
  return false;
}

}  // namespace

void create_instance(InstanceOwner& out, bool validation, bool sync_validation,
                     std::shared_ptr<ValidationLog> log, bool* validation_on) {
  uint32_t loader_version = VK_API_VERSION_1_0;
  check(vkEnumerateInstanceVersion(&loader_version), "vkEnumerateInstanceVersion");
  if (loader_version < VK_API_VERSION_1_1)
    fail(ErrorKind::Device, "the Vulkan loader supports only Vulkan 1.0; 1.1 or newer is required");
  auto app = vk_struct<VkApplicationInfo>(VK_STRUCTURE_TYPE_APPLICATION_INFO);
  app.pApplicationName = "deeplsd";
  app.pEngineName = "dlsd_runtime";
  app.apiVersion = loader_version >= VK_API_VERSION_1_2 ? VK_API_VERSION_1_2 : VK_API_VERSION_1_1;

  const char* layer = "VK_LAYER_KHRONOS_validation";
  const bool use_layer = validation && has_layer(layer);
  const bool use_utils = use_layer && has_instance_extension(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
  *validation_on = use_layer;
  std::vector<const char*> exts;
  if (use_utils) exts.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);

  out.log = std::move(log);
  auto dbg =
      vk_struct<VkDebugUtilsMessengerCreateInfoEXT>(VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT);
  dbg.messageSeverity =
      VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  dbg.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                    VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
  dbg.pfnUserCallback = on_message;
  dbg.pUserData = out.log.get();
  VkValidationFeatureEnableEXT sync = VK_VALIDATION_FEATURE_ENABLE_SYNCHRONIZATION_VALIDATION_EXT;
  auto features = vk_struct<VkValidationFeaturesEXT>(VK_STRUCTURE_TYPE_VALIDATION_FEATURES_EXT);
  features.enabledValidationFeatureCount = 1;
  features.pEnabledValidationFeatures = &sync;

  auto ci = vk_struct<VkInstanceCreateInfo>(VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO);
  ci.pApplicationInfo = &app;
  ci.enabledLayerCount = use_layer ? 1 : 0;
  ci.ppEnabledLayerNames = &layer;
  ci.enabledExtensionCount = static_cast<uint32_t>(exts.size());
  ci.ppEnabledExtensionNames = exts.data();
  if (use_utils) {
    ci.pNext = &dbg;  // also reports problems during vkCreateInstance itself
    if (sync_validation) dbg.pNext = &features;
  }
  VkResult r = vkCreateInstance(&ci, nullptr, &out.instance);
  if (r == VK_ERROR_INCOMPATIBLE_DRIVER)
    fail(ErrorKind::Device,
         "vkCreateInstance failed: VK_ERROR_INCOMPATIBLE_DRIVER (no Vulkan driver found; install "
         "mesa-vulkan-drivers for lavapipe, or check VK_ICD_FILENAMES)");
  check(r, "vkCreateInstance");
  if (use_utils) {
    auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(out.instance, "vkCreateDebugUtilsMessengerEXT"));
    dbg.pNext = nullptr;
    if (create) check(create(out.instance, &dbg, nullptr, &out.messenger), "vkCreateDebugUtilsMessengerEXT");
    out.set_name = reinterpret_cast<PFN_vkSetDebugUtilsObjectNameEXT>(
        vkGetInstanceProcAddr(out.instance, "vkSetDebugUtilsObjectNameEXT"));
  }
}

}  // namespace detail

Context::Context(const ContextOptions& options) : core_(std::make_shared<detail::DeviceCore>()) {
  auto& c = *core_;
  detail::create_instance(c.inst, options.validation, options.sync_validation, options.validation_log,
                          &c.validation);
  c.force_staging = options.force_staging;
  uint32_t n = 0;
  check(vkEnumeratePhysicalDevices(c.inst.instance, &n, nullptr), "vkEnumeratePhysicalDevices");
  std::vector<VkPhysicalDevice> pds(n);
  check(vkEnumeratePhysicalDevices(c.inst.instance, &n, pds.data()), "vkEnumeratePhysicalDevices");
  std::vector<DeviceInfo> infos;
  for (uint32_t i = 0; i < n; ++i) infos.push_back(query_device(pds[i], i));
  c.info = select_device(infos, options.device);
  c.physical = pds[c.info.index];
  vkGetPhysicalDeviceMemoryProperties(c.physical, &c.memory);

  uint32_t nq = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(c.physical, &nq, nullptr);
  std::vector<VkQueueFamilyProperties> queues(nq);
  vkGetPhysicalDeviceQueueFamilyProperties(c.physical, &nq, queues.data());
  // Prefer a compute-only family (async compute on GPUs), else any family with compute.
  int family = -1;
  for (uint32_t i = 0; i < nq; ++i)
    if ((queues[i].queueFlags & VK_QUEUE_COMPUTE_BIT) && !(queues[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) &&
        queues[i].timestampValidBits > 0)
      family = static_cast<int>(i);
  for (uint32_t i = 0; i < nq && family < 0; ++i)
    if (queues[i].queueFlags & VK_QUEUE_COMPUTE_BIT) family = static_cast<int>(i);
  c.queue_family = static_cast<uint32_t>(family);
  if (queues[c.queue_family].timestampValidBits == 0) c.info.limits.timestamp_period_ns = 0;

  const float priority = 1.0f;
  auto qci = vk_struct<VkDeviceQueueCreateInfo>(VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO);
  qci.queueFamilyIndex = c.queue_family;
  qci.queueCount = 1;
  qci.pQueuePriorities = &priority;
  auto dci = vk_struct<VkDeviceCreateInfo>(VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO);
  dci.queueCreateInfoCount = 1;
  dci.pQueueCreateInfos = &qci;
  const char* calibration = VK_EXT_CALIBRATED_TIMESTAMPS_EXTENSION_NAME;
  c.info.calibrated_timestamps =
      c.info.limits.timestamp_period_ns > 0 && detail::has_monotonic_calibration(c.inst.instance, c.physical);
  if (c.info.calibrated_timestamps) {
    dci.enabledExtensionCount = 1;
    dci.ppEnabledExtensionNames = &calibration;
  }
  check(vkCreateDevice(c.physical, &dci, nullptr, &c.dev.device), "vkCreateDevice");
  vkGetDeviceQueue(c.dev.device, c.queue_family, 0, &c.queue);
  if (c.info.calibrated_timestamps)
    c.calibrate = reinterpret_cast<PFN_vkGetCalibratedTimestampsEXT>(
        vkGetDeviceProcAddr(c.dev.device, "vkGetCalibratedTimestampsEXT"));
  c.info.calibrated_timestamps = c.calibrate != nullptr;

  auto pci = vk_struct<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
  pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  pci.queueFamilyIndex = c.queue_family;
  VkCommandPool pool = VK_NULL_HANDLE;
  check(vkCreateCommandPool(c.dev.device, &pci, nullptr, &pool), "vkCreateCommandPool");
  c.one_shot_pool = UniqueCommandPool(c.dev.device, pool);
  auto fci = vk_struct<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
  VkFence fence = VK_NULL_HANDLE;
  check(vkCreateFence(c.dev.device, &fci, nullptr, &fence), "vkCreateFence");
  c.one_shot_fence = UniqueFence(c.dev.device, fence);
}

Context::~Context() = default;
Context::Context(Context&&) noexcept = default;
Context& Context::operator=(Context&&) noexcept = default;

const DeviceInfo& Context::info() const {
  return core_->info;
}
bool Context::validation_enabled() const {
  return core_->validation;
}
bool Context::force_staging() const {
  return core_->force_staging;
}
VkDevice Context::device() const {
  return core_->dev.device;
}
VkQueue Context::queue() const {
  return core_->queue;
}
uint32_t Context::queue_family() const {
  return core_->queue_family;
}

void Context::run_now(const std::function<void(VkCommandBuffer)>& record) const {
  auto& c = *core_;
  auto ai = vk_struct<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
  ai.commandPool = c.one_shot_pool.get();
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  VkCommandBuffer cb = VK_NULL_HANDLE;
  check(vkAllocateCommandBuffers(c.dev.device, &ai, &cb), "vkAllocateCommandBuffers");
  struct Free {
    VkDevice d;
    VkCommandPool p;
    VkCommandBuffer b;
    ~Free() { vkFreeCommandBuffers(d, p, 1, &b); }
  } guard{c.dev.device, c.one_shot_pool.get(), cb};
  auto bi = vk_struct<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
  bi.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
  check(vkBeginCommandBuffer(cb, &bi), "vkBeginCommandBuffer");
  record(cb);
  check(vkEndCommandBuffer(cb), "vkEndCommandBuffer");
  auto si = vk_struct<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb;
  VkFence fence = c.one_shot_fence.get();
  check(vkResetFences(c.dev.device, 1, &fence), "vkResetFences");
  check(vkQueueSubmit(c.queue, 1, &si, fence), "vkQueueSubmit");
  check(vkWaitForFences(c.dev.device, 1, &fence, VK_TRUE, UINT64_MAX), "vkWaitForFences");
}

uint32_t Context::find_memory_type(uint32_t type_bits, std::initializer_list<VkMemoryPropertyFlags> prefs,
                                   VkMemoryPropertyFlags* chosen) const {
  const auto& mem = core_->memory;
  for (VkMemoryPropertyFlags want : prefs)
    for (uint32_t t = 0; t < mem.memoryTypeCount; ++t)
      if ((type_bits & (1u << t)) && (mem.memoryTypes[t].propertyFlags & want) == want) {
        if (chosen) *chosen = mem.memoryTypes[t].propertyFlags;
        return t;
      }
  fail(ErrorKind::Device, "no Vulkan memory type fits (type bits 0x" + std::to_string(type_bits) + ")");
}

void Context::set_name(VkObjectType type, uint64_t handle, const std::string& name) const {
  if (!core_->inst.set_name) return;
  auto ni = vk_struct<VkDebugUtilsObjectNameInfoEXT>(VK_STRUCTURE_TYPE_DEBUG_UTILS_OBJECT_NAME_INFO_EXT);
  ni.objectType = type;
  ni.objectHandle = handle;
  ni.pObjectName = name.c_str();
  core_->inst.set_name(core_->dev.device, &ni);
}

}  // namespace dlsd::rt
