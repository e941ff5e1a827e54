#include "dlsd/runtime/command.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "core.hpp"
#include "dlsd/error.hpp"
#include "dlsd/runtime/vk_check.hpp"

namespace dlsd::rt {

namespace {
constexpr uint32_t kSetsPerPool = 256;
constexpr uint32_t kQueriesPerPool = 512;  // 2 per dispatch

[[noreturn]] void bad_dispatch(const Kernel& k, const std::string& why) {
  fail(ErrorKind::Internal, "dispatch of kernel '" + k.desc().name + "': " + why);
}

int64_t host_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

int64_t ticks_to_ns(uint64_t ticks, double period_ns) {
  return period_ns == 1.0 ? static_cast<int64_t>(ticks)
                          : std::llround(static_cast<double>(ticks) * period_ns);
}

// Host steady-clock ns minus device timestamp ns (see DispatchTime): calibrated where the device
// can, else the largest lower bound "submitted <= first timestamp + offset" seen on this device.
int64_t clock_offset(detail::DeviceCore& c, double period_ns, uint64_t first_tick, int64_t submitted_ns) {
  if (c.calibrate) {
    VkCalibratedTimestampInfoEXT info[2];
    for (auto& i : info)
      i = vk_struct<VkCalibratedTimestampInfoEXT>(VK_STRUCTURE_TYPE_CALIBRATED_TIMESTAMP_INFO_EXT);
    info[0].timeDomain = VK_TIME_DOMAIN_DEVICE_EXT;
    info[1].timeDomain = VK_TIME_DOMAIN_CLOCK_MONOTONIC_EXT;
    uint64_t ts[2] = {0, 0}, deviation = 0;
    if (c.calibrate(c.dev.device, 2, info, ts, &deviation) == VK_SUCCESS)
      return static_cast<int64_t>(ts[1]) - ticks_to_ns(ts[0], period_ns);
  }
  c.clock_offset_ns = std::max(c.clock_offset_ns, submitted_ns - ticks_to_ns(first_tick, period_ns));
  return c.clock_offset_ns;
}
}  // namespace

CommandList::CommandList(const Context& ctx, CommandListOptions options)
    : core_(ctx.core()), options_(options) {
  VkDevice dev = ctx.device();
  auto pci = vk_struct<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
  pci.queueFamilyIndex = ctx.queue_family();
  pci.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
  VkCommandPool pool = VK_NULL_HANDLE;
  check(vkCreateCommandPool(dev, &pci, nullptr, &pool), "vkCreateCommandPool");
  pool_ = UniqueCommandPool(dev, pool);
  auto fci = vk_struct<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
  VkFence fence = VK_NULL_HANDLE;
  check(vkCreateFence(dev, &fci, nullptr, &fence), "vkCreateFence");
  fence_ = UniqueFence(dev, fence);
  auto ai = vk_struct<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
  ai.commandPool = pool;
  ai.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  ai.commandBufferCount = 1;
  check(vkAllocateCommandBuffers(dev, &ai, &cb_), "vkAllocateCommandBuffers");
  timestamps_ = options_.timestamps && ctx.info().limits.timestamp_period_ns > 0;
}

CommandList::~CommandList() {
  // A pending submission must finish before its command buffer and descriptors go away.
  if (pending_) {
    VkFence f = fence_.get();
    vkWaitForFences(core_->dev.device, 1, &f, VK_TRUE, UINT64_MAX);
  }
}

void CommandList::begin_if_needed() {
  if (ended_) fail(ErrorKind::Internal, "CommandList: recording after submit(); call reset() first");
  if (recording_) return;
  auto bi = vk_struct<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
  check(vkBeginCommandBuffer(cb_, &bi), "vkBeginCommandBuffer");
  recording_ = true;
  // Orders this submission after earlier ones (device writes) and host writes.
  auto mb = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
  mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT | VK_ACCESS_HOST_WRITE_BIT;
  mb.dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_READ_BIT |
                     VK_ACCESS_TRANSFER_WRITE_BIT;  // (copy() too)
  vkCmdPipelineBarrier(
      cb_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT | VK_PIPELINE_STAGE_HOST_BIT,
      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 1, &mb, 0, nullptr, 0,
      nullptr);
}

void CommandList::record_barrier() {
  // Compute and transfer (copy()) accesses on both sides.
  constexpr VkAccessFlags kAccess = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_SHADER_READ_BIT |
                                    VK_ACCESS_TRANSFER_READ_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
  constexpr VkPipelineStageFlags kStages =
      VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT;
  auto mb = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
  mb.srcAccessMask = kAccess;
  mb.dstAccessMask = kAccess;
  vkCmdPipelineBarrier(cb_, kStages, kStages, 0, 1, &mb, 0, nullptr, 0, nullptr);
  written_.clear();
  read_.clear();
  ++barriers_;
}

void CommandList::barrier() {
  begin_if_needed();
  record_barrier();
}

VkDescriptorSet CommandList::allocate_set(VkDescriptorSetLayout layout) {
  VkDevice dev = core_->dev.device;
  for (;;) {
    if (pool_cursor_ == descriptor_pools_.size()) {
      const VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, kSetsPerPool * 8},
                                            {VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER, kSetsPerPool * 8},
                                            {VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER, kSetsPerPool * 8}};
      auto pci = vk_struct<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
      pci.maxSets = kSetsPerPool;
      pci.poolSizeCount = 3;
      pci.pPoolSizes = sizes;
      VkDescriptorPool pool = VK_NULL_HANDLE;
      check(vkCreateDescriptorPool(dev, &pci, nullptr, &pool), "vkCreateDescriptorPool");
      descriptor_pools_.emplace_back(dev, pool);
    }
    auto ai = vk_struct<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
    ai.descriptorPool = descriptor_pools_[pool_cursor_].get();
    ai.descriptorSetCount = 1;
    ai.pSetLayouts = &layout;
    VkDescriptorSet set = VK_NULL_HANDLE;
    const VkResult r = vkAllocateDescriptorSets(dev, &ai, &set);
    if (r == VK_SUCCESS) {
      ++set_count_in_pool_;
      return set;
    }
    if (r != VK_ERROR_OUT_OF_POOL_MEMORY && r != VK_ERROR_FRAGMENTED_POOL)
      check(r, "vkAllocateDescriptorSets");
    // A fresh pool that cannot hold one set means the kernel has more bindings than a pool.
    if (pool_cursor_ + 1 == descriptor_pools_.size() && set_count_in_pool_ == 0)
      fail(ErrorKind::Internal, "vkAllocateDescriptorSets failed on a fresh descriptor pool");
    ++pool_cursor_;
    set_count_in_pool_ = 0;
  }
}

void CommandList::write_timestamp(uint32_t q) {
  VkDevice dev = core_->dev.device;
  const uint32_t pool_index = q / kQueriesPerPool;
  if (pool_index == query_pools_.size()) {
    auto qci = vk_struct<VkQueryPoolCreateInfo>(VK_STRUCTURE_TYPE_QUERY_POOL_CREATE_INFO);
    qci.queryType = VK_QUERY_TYPE_TIMESTAMP;
    qci.queryCount = kQueriesPerPool;
    VkQueryPool pool = VK_NULL_HANDLE;
    check(vkCreateQueryPool(dev, &qci, nullptr, &pool), "vkCreateQueryPool");
    query_pools_.emplace_back(dev, pool);
  }
  VkQueryPool pool = query_pools_[pool_index].get();
  if (q % kQueriesPerPool == 0) vkCmdResetQueryPool(cb_, pool, 0, kQueriesPerPool);
  vkCmdWriteTimestamp(cb_, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, pool, q % kQueriesPerPool);
}

void CommandList::dispatch(const Kernel& k, const std::vector<Arg>& args, std::span<const std::byte> push,
                           std::array<uint32_t, 3> groups, const std::string& label) {
  const KernelDesc& d = k.desc();
  const DeviceLimits& lim = core_->info.limits;
  if (!k.pipeline()) bad_dispatch(k, "empty Kernel");
  if (args.size() != d.bindings.size())
    bad_dispatch(
        k, std::to_string(args.size()) + " arguments for " + std::to_string(d.bindings.size()) + " bindings");
  if (push.size() != d.push_size)
    bad_dispatch(k, "push constants of " + std::to_string(push.size()) + " bytes, the kernel declares " +
                        std::to_string(d.push_size));
  for (int a = 0; a < 3; ++a)
    if (groups[a] == 0 || groups[a] > lim.max_workgroup_count[a])
      bad_dispatch(k, "workgroup count " + std::to_string(groups[a]) + " on axis " + std::to_string(a) +
                          " outside [1, " + std::to_string(lim.max_workgroup_count[a]) + "]");

  begin_if_needed();
  std::vector<Span> spans;
  std::vector<Access> access;
  for (size_t i = 0; i < args.size(); ++i) {
    const Arg& a = args[i];
    if (!a.buffer || !a.buffer->handle()) bad_dispatch(k, "argument " + std::to_string(i) + " has no buffer");
    const bool texel = d.bindings[i] != Binding::StorageBuffer;
    if (texel != (a.view != VK_NULL_HANDLE))
      bad_dispatch(
          k, "argument " + std::to_string(i) + (texel ? " must be a TexelView" : " must be a buffer range"));
    if (!texel && (a.offset % lim.min_storage_offset_alignment || a.bytes > lim.max_storage_buffer_range))
      bad_dispatch(k, "argument " + std::to_string(i) + ": storage range offset " + std::to_string(a.offset) +
                          " bytes " + std::to_string(a.bytes) + " (alignment " +
                          std::to_string(lim.min_storage_offset_alignment) + ", max range " +
                          std::to_string(lim.max_storage_buffer_range) + ")");
    spans.push_back({a.buffer->handle(), a.offset, a.offset + a.bytes});
    access.push_back(a.access);
  }
  track(spans, access);

  VkDescriptorSet set = allocate_set(k.set_layout());
  std::vector<VkDescriptorBufferInfo> infos(args.size());
  std::vector<VkBufferView> views(args.size());
  std::vector<VkWriteDescriptorSet> writes(args.size());
  for (size_t i = 0; i < args.size(); ++i) {
    VkWriteDescriptorSet& w = writes[i];
    w = vk_struct<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
    w.dstSet = set;
    w.dstBinding = static_cast<uint32_t>(i);
    w.descriptorCount = 1;
    switch (d.bindings[i]) {
      case Binding::StorageBuffer:
        w.descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
        infos[i] = {args[i].buffer->handle(), args[i].offset, args[i].bytes};
        w.pBufferInfo = &infos[i];
        break;
      case Binding::UniformTexelBuffer:
      case Binding::StorageTexelBuffer:
        w.descriptorType = d.bindings[i] == Binding::UniformTexelBuffer
                               ? VK_DESCRIPTOR_TYPE_UNIFORM_TEXEL_BUFFER
                               : VK_DESCRIPTOR_TYPE_STORAGE_TEXEL_BUFFER;
        views[i] = args[i].view;
        w.pTexelBufferView = &views[i];
        break;
    }
  }
  vkUpdateDescriptorSets(core_->dev.device, static_cast<uint32_t>(writes.size()), writes.data(), 0, nullptr);

  const uint32_t q = static_cast<uint32_t>(labels_.size()) * 2;
  if (timestamps_) write_timestamp(q);
  vkCmdBindPipeline(cb_, VK_PIPELINE_BIND_POINT_COMPUTE, k.pipeline());
  vkCmdBindDescriptorSets(cb_, VK_PIPELINE_BIND_POINT_COMPUTE, k.layout(), 0, 1, &set, 0, nullptr);
  if (!push.empty())
    vkCmdPushConstants(cb_, k.layout(), VK_SHADER_STAGE_COMPUTE_BIT, 0, static_cast<uint32_t>(push.size()),
                       push.data());
  vkCmdDispatch(cb_, groups[0], groups[1], groups[2]);
  if (timestamps_) write_timestamp(q + 1);
  labels_.push_back(label.empty() ? d.name : label);
}

void CommandList::track(const std::vector<Span>& spans, const std::vector<Access>& access) {
  // Hazards against accesses since the last barrier: RAW, WAW (memory) and WAR (execution).
  auto overlaps = [](const std::vector<Span>& list, const Span& s) {
    for (const auto& o : list)
      if (o.buffer == s.buffer && o.begin < s.end && s.begin < o.end) return true;
    return false;
  };
  bool hazard = false;
  for (size_t i = 0; i < spans.size(); ++i)
    if (overlaps(written_, spans[i]) || (access[i] != Access::Read && overlaps(read_, spans[i])))
      hazard = true;
  if (hazard && options_.auto_barriers) record_barrier();
  for (size_t i = 0; i < spans.size(); ++i) {
    (access[i] == Access::Read ? read_ : written_).push_back(spans[i]);
    if (access[i] == Access::ReadWrite) read_.push_back(spans[i]);
  }
}

void CommandList::copy(const Buffer& src, VkDeviceSize src_offset, const Buffer& dst, VkDeviceSize dst_offset,
                       VkDeviceSize bytes, const std::string& label) {
  if (!src.handle() || !dst.handle() || bytes == 0 || src_offset > src.size() ||
      bytes > src.size() - src_offset || dst_offset > dst.size() || bytes > dst.size() - dst_offset)
    fail(ErrorKind::Internal, "CommandList::copy '" + label + "': range [" + std::to_string(src_offset) +
                                  ", +" + std::to_string(bytes) + ") of '" + src.name() + "' to " +
                                  std::to_string(dst_offset) + " of '" + dst.name() + "' is out of bounds");
  begin_if_needed();
  track({{src.handle(), src_offset, src_offset + bytes}, {dst.handle(), dst_offset, dst_offset + bytes}},
        {Access::Read, Access::Write});
  const uint32_t q = static_cast<uint32_t>(labels_.size()) * 2;
  if (timestamps_) write_timestamp(q);
  const VkBufferCopy region{src_offset, dst_offset, bytes};
  vkCmdCopyBuffer(cb_, src.handle(), dst.handle(), 1, &region);
  if (timestamps_) write_timestamp(q + 1);
  labels_.push_back(label.empty() ? "copy" : label);
}

// The timestamps go to a mapped buffer inside the command buffer (vkCmdCopyQueryPoolResults, after
// every query is available), so that wait() reads them from memory: vkGetQueryPoolResults may
// wait for more than this submission (lavapipe's waits for the device to idle, i.e. for the
// next image's forward too, which would undo double buffering).
void CommandList::record_timestamp_copy() {
  const size_t n = labels_.size() * 2;
  const VkDeviceSize bytes = n * sizeof(uint64_t);
  if (!ticks_ || ticks_->size() < bytes)
    ticks_.emplace(Context(core_), bytes, BufferKind::Staging, "timestamps");
  for (size_t p = 0; p * kQueriesPerPool < n; ++p) {
    const size_t first = p * kQueriesPerPool;
    const auto count = static_cast<uint32_t>(std::min<size_t>(kQueriesPerPool, n - first));
    vkCmdCopyQueryPoolResults(cb_, query_pools_[p].get(), 0, count, ticks_->handle(),
                              first * sizeof(uint64_t), sizeof(uint64_t),
                              VK_QUERY_RESULT_64_BIT | VK_QUERY_RESULT_WAIT_BIT);
  }
}

void CommandList::submit() {
  if (pending_) fail(ErrorKind::Internal, "CommandList::submit: the previous submission was not waited for");
  if (!ended_) {
    begin_if_needed();
    if (timestamps_ && !labels_.empty()) record_timestamp_copy();
    // Device writes (shaders, copies) become visible to the host after the fence wait.
    auto mb = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
    mb.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cb_, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_TRANSFER_BIT,
                         VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0, nullptr, 0, nullptr);
    check(vkEndCommandBuffer(cb_), "vkEndCommandBuffer");
    recording_ = false;
    ended_ = true;
  }
  VkFence f = fence_.get();
  check(vkResetFences(core_->dev.device, 1, &f), "vkResetFences");
  auto si = vk_struct<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
  si.commandBufferCount = 1;
  si.pCommandBuffers = &cb_;
  submitted_ns_ = host_now_ns();
  check(vkQueueSubmit(core_->queue, 1, &si, f), "vkQueueSubmit");
  pending_ = true;
}

void CommandList::wait() {
  if (!pending_) fail(ErrorKind::Internal, "CommandList::wait: nothing was submitted");
  VkFence f = fence_.get();
  pending_ = false;
  check(vkWaitForFences(core_->dev.device, 1, &f, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  timings_.clear();
  if (!timestamps_) return;
  const double period_ms = core_->info.limits.timestamp_period_ns * 1e-6;
  std::vector<uint64_t> ticks(labels_.size() * 2);
  if (!ticks.empty()) std::memcpy(ticks.data(), ticks_->data(), ticks.size() * sizeof(uint64_t));
  if (ticks.empty()) return;
  const double period_ns = core_->info.limits.timestamp_period_ns;
  const int64_t offset = clock_offset(*core_, period_ns, ticks.front(), submitted_ns_);
  for (size_t i = 0; i < labels_.size(); ++i)
    timings_.push_back({labels_[i], static_cast<double>(ticks[2 * i + 1] - ticks[2 * i]) * period_ms,
                        ticks_to_ns(ticks[2 * i], period_ns) + offset,
                        ticks_to_ns(ticks[2 * i + 1], period_ns) + offset});
}

void CommandList::reset() {
  if (pending_) wait();
  check(vkResetCommandBuffer(cb_, 0), "vkResetCommandBuffer");
  for (auto& p : descriptor_pools_)
    check(vkResetDescriptorPool(core_->dev.device, p.get(), 0), "vkResetDescriptorPool");
  pool_cursor_ = 0;
  set_count_in_pool_ = 0;
  recording_ = ended_ = false;
  labels_.clear();
  written_.clear();
  read_.clear();
  barriers_ = 0;
  timings_.clear();
}

}  // namespace dlsd::rt
