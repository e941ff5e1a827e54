// Context: a headless Vulkan instance + one logical device with one compute queue.
//
// Ownership: the Context and every object made from it (Buffer, Kernel, CommandList) share a
// reference to one internal DeviceCore that owns the VkInstance, the debug messenger and the
// VkDevice. The device is destroyed only after the last object that uses it, so teardown
// order is right by construction, whatever order the user drops things in.
// Not thread-safe: use a Context (and its objects) from one thread at a time.
#pragma once

#include <vulkan/vulkan.h>

#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "dlsd/runtime/device.hpp"

namespace dlsd::rt {

// Collects validation-layer messages (thread-safe: the layer may call from any thread).
class ValidationLog {
 public:
  void add(std::string msg);
  std::vector<std::string> messages() const;
  void clear();
  bool empty() const;

 private:
  mutable std::mutex mu_;
  std::vector<std::string> messages_;
};

struct ContextOptions {
  // "" = best device (discrete > integrated > virtual > CPU), digits = index, else a
  // case-insensitive name substring (see select_device).
  std::string device;
  // Enable VK_LAYER_KHRONOS_validation when installed (silently off when it is not;
  // Context::validation_enabled() tells). Messages go to `validation_log` when set, else to
  // stderr.
  bool validation = false;
  // Also enable the layer's synchronization validation (reports missing barriers).
  bool sync_validation = false;
  std::shared_ptr<ValidationLog> validation_log;
  // Keep device-local buffers unmapped even on unified memory, so every upload/download goes
  // through a staging buffer (tests the discrete-GPU path on lavapipe).
  bool force_staging = false;
};

namespace detail {
struct DeviceCore;
}

class Context {
 public:
  explicit Context(const ContextOptions& options = {});
  // Another handle to an existing device (used by the objects made from a Context).
  explicit Context(std::shared_ptr<detail::DeviceCore> core) : core_(std::move(core)) {}
  ~Context();
  Context(Context&&) noexcept;
  Context& operator=(Context&&) noexcept;

  const DeviceInfo& info() const;
  bool validation_enabled() const;
  bool force_staging() const;
  VkDevice device() const;
  VkQueue queue() const;
  uint32_t queue_family() const;

  // Runs `record` in a one-shot command buffer and waits for it (uploads, downloads).
  void run_now(const std::function<void(VkCommandBuffer)>& record) const;

  // Memory type index for `type_bits` among the preference list (first set that exists wins);
  // throws Error(Device) when none fits.
  uint32_t find_memory_type(uint32_t type_bits, std::initializer_list<VkMemoryPropertyFlags> prefs,
                            VkMemoryPropertyFlags* chosen = nullptr) const;

  // Attaches a debug name (shown in validation messages) when VK_EXT_debug_utils is on.
  void set_name(VkObjectType type, uint64_t handle, const std::string& name) const;

  const std::shared_ptr<detail::DeviceCore>& core() const { return core_; }

 private:
  std::shared_ptr<detail::DeviceCore> core_;
};

}  // namespace dlsd::rt
