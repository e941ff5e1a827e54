// CommandList: records many dispatches (and buffer copies) into one command buffer, inserts the
// barriers the recorded accesses need (by default), submits with a fence and reads back GPU
// timestamps per dispatch.
#pragma once

#include <vulkan/vulkan.h>

#include <array>
#include <cstddef>
#include <initializer_list>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "dlsd/runtime/buffer.hpp"
#include "dlsd/runtime/context.hpp"
#include "dlsd/runtime/handle.hpp"
#include "dlsd/runtime/kernel.hpp"

namespace dlsd::rt {

enum class Access { Read, Write, ReadWrite };

// One bound resource of a dispatch: a storage-buffer range or a texel view, with the way the
// kernel uses it (drives the automatic barriers).
struct Arg {
  const Buffer* buffer = nullptr;
  VkDeviceSize offset = 0;
  VkDeviceSize bytes = VK_WHOLE_SIZE;
  VkBufferView view = VK_NULL_HANDLE;
  Access access = Access::Read;

  static Arg in(const Buffer& b) { return {&b, 0, b.size(), VK_NULL_HANDLE, Access::Read}; }
  static Arg out(const Buffer& b) { return {&b, 0, b.size(), VK_NULL_HANDLE, Access::Write}; }
  static Arg inout(const Buffer& b) { return {&b, 0, b.size(), VK_NULL_HANDLE, Access::ReadWrite}; }
  static Arg in(const BufferRange& r) { return range(r, Access::Read); }
  static Arg out(const BufferRange& r) { return range(r, Access::Write); }
  static Arg inout(const BufferRange& r) { return range(r, Access::ReadWrite); }
  static Arg in(const TexelView& v) { return view_of(v, Access::Read); }
  static Arg out(const TexelView& v) { return view_of(v, Access::Write); }
  static Arg inout(const TexelView& v) { return view_of(v, Access::ReadWrite); }

 private:
  static Arg range(const BufferRange& r, Access a) {
    return {r.buffer, r.offset, r.bytes == VK_WHOLE_SIZE ? r.buffer->size() - r.offset : r.bytes,
            VK_NULL_HANDLE, a};
  }
  static Arg view_of(const TexelView& v, Access a) {
    return {v.buffer(), v.offset(), v.bytes(), v.handle(), a};
  }
};

struct CommandListOptions {
  // Insert a compute->compute barrier before a dispatch that reads or writes what an earlier
  // dispatch wrote, or writes what it read (since the last barrier). Off only in tests.
  bool auto_barriers = true;
  // Record a GPU timestamp before and after each dispatch (when the queue supports them).
  bool timestamps = true;
};

// One dispatch or copy of a waited submission: its GPU time, and where it ran on the host's
// std::chrono::steady_clock (ns): the device timestamps mapped through vkGetCalibratedTimestampsEXT
// where the device offers it (DeviceInfo::calibrated_timestamps), else through the estimate
// "the first timestamp of a submission is not earlier than its vkQueueSubmit" (the largest such
// bound over the device's submissions; exact to the queue's start latency on an idle queue).
struct DispatchTime {
  std::string label;
  double ms = 0;
  int64_t begin_ns = 0, end_ns = 0;
};

class CommandList {
 public:
  explicit CommandList(const Context& ctx, CommandListOptions options = {});
  CommandList(const CommandList&) = delete;
  CommandList& operator=(const CommandList&) = delete;
  ~CommandList();

  // Records one dispatch. Checks (dlsd::Error Internal): argument count and kinds against the
  // kernel's bindings, push-constant size, workgroup counts against the device limits, and
  // storage-range limits/alignment.
  void dispatch(const Kernel& k, const std::vector<Arg>& args, std::span<const std::byte> push,
                std::array<uint32_t, 3> groups, const std::string& label = {});
  template <typename Push>
  void dispatch(const Kernel& k, std::initializer_list<Arg> args, const Push& push,
                std::array<uint32_t, 3> groups, const std::string& label = {}) {
    dispatch(k, std::vector<Arg>(args), std::as_bytes(std::span<const Push, 1>(&push, 1)), groups, label);
  }
  void dispatch(const Kernel& k, std::initializer_list<Arg> args, std::array<uint32_t, 3> groups,
                const std::string& label = {}) {
    dispatch(k, std::vector<Arg>(args), {}, groups, label);
  }

  // Records a buffer-to-buffer copy (vkCmdCopyBuffer) with the same hazard tracking and
  // timestamps as a dispatch: uploads from and downloads to persistent staging buffers go in the
  // same command buffer as the kernels (one submission per image, no waits in between).
  void copy(const Buffer& src, VkDeviceSize src_offset, const Buffer& dst, VkDeviceSize dst_offset,
            VkDeviceSize bytes, const std::string& label = {});
  // An explicit full memory barrier between compute and transfer work.
  void barrier();
  // Ends recording (on the first call) and submits; resubmitting a recorded list is allowed
  // once the previous submission was waited for.
  void submit();
  // Waits for the last submission (fence) and reads the timestamps.
  void wait();
  void run() {
    submit();
    wait();
  }
  // Drops everything recorded; the list can be recorded again.
  void reset();

  size_t dispatch_count() const { return labels_.size(); }
  size_t barrier_count() const { return barriers_; }
  // Per-dispatch GPU time of the last waited submission (empty without timestamp support).
  const std::vector<DispatchTime>& timings() const { return timings_; }

 private:
  struct Span {
    VkBuffer buffer;
    VkDeviceSize begin, end;
  };
  void begin_if_needed();
  void record_barrier();
  void track(const std::vector<Span>& spans, const std::vector<Access>& access);
  VkDescriptorSet allocate_set(VkDescriptorSetLayout layout);
  void write_timestamp(uint32_t query_index);
  void record_timestamp_copy();

  std::shared_ptr<detail::DeviceCore> core_;
  CommandListOptions options_;
  UniqueCommandPool pool_;
  UniqueFence fence_;
  std::vector<UniqueDescriptorPool> descriptor_pools_;
  size_t pool_cursor_ = 0, set_count_in_pool_ = 0;
  std::vector<UniqueQueryPool> query_pools_;
  std::optional<Buffer> ticks_;  // the timestamps of the last submission, copied by the device
  VkCommandBuffer cb_ = VK_NULL_HANDLE;
  bool recording_ = false, ended_ = false, pending_ = false;
  bool timestamps_ = false;
  int64_t submitted_ns_ = 0;  // host steady clock at the last vkQueueSubmit
  std::vector<std::string> labels_;
  std::vector<Span> written_, read_;
  size_t barriers_ = 0;
  std::vector<DispatchTime> timings_;
};

}  // namespace dlsd::rt
