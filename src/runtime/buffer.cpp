#include "dlsd/runtime/buffer.hpp"

#include <cstring>

#include "core.hpp"
#include "dlsd/error.hpp"
#include "dlsd/runtime/vk_check.hpp"

namespace dlsd::rt {

Buffer::Buffer(const Context& ctx, VkDeviceSize bytes, BufferKind kind, const std::string& name)
    : core_(ctx.core()), size_(bytes), name_(name) {
  if (bytes == 0) fail(ErrorKind::Internal, "Buffer '" + name + "': size 0");
  VkDevice dev = ctx.device();
  auto bci = vk_struct<VkBufferCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO);
  bci.size = bytes;
  bci.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT | VK_BUFFER_USAGE_UNIFORM_TEXEL_BUFFER_BIT |
              VK_BUFFER_USAGE_STORAGE_TEXEL_BUFFER_BIT | VK_BUFFER_USAGE_TRANSFER_SRC_BIT |
              VK_BUFFER_USAGE_TRANSFER_DST_BIT;
  bci.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VkBuffer b = VK_NULL_HANDLE;
  // The call names the buffer and its size: an out-of-memory failure then says what was asked for.
  const std::string what = "buffer '" + name + "' of " + std::to_string(bytes) + " bytes: ";
  check(vkCreateBuffer(dev, &bci, nullptr, &b), (what + "vkCreateBuffer").c_str());
  buffer_ = UniqueBuffer(dev, b);
  VkMemoryRequirements req{};
  vkGetBufferMemoryRequirements(dev, b, &req);

  constexpr VkMemoryPropertyFlags kDevice = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  constexpr VkMemoryPropertyFlags kHost =
      VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  constexpr VkMemoryPropertyFlags kCached = kHost | VK_MEMORY_PROPERTY_HOST_CACHED_BIT;
  uint32_t type = 0;
  bool map = false;
  if (kind == BufferKind::Staging) {
    type = ctx.find_memory_type(req.memoryTypeBits, {kCached, kHost}, &flags_);
    map = true;
  } else if (ctx.info().unified_memory && !ctx.force_staging()) {
    // Unified memory: device-local and mapped, no staging copies (ordered fallbacks).
    type =
        ctx.find_memory_type(req.memoryTypeBits, {kDevice | kCached, kDevice | kHost, kDevice, 0}, &flags_);
    map = (flags_ & kHost) == kHost;
  } else {
    type = ctx.find_memory_type(req.memoryTypeBits, {kDevice, 0}, &flags_);
  }
  auto ai = vk_struct<VkMemoryAllocateInfo>(VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO);
  ai.allocationSize = req.size;
  ai.memoryTypeIndex = type;
  VkDeviceMemory m = VK_NULL_HANDLE;
  check(vkAllocateMemory(dev, &ai, nullptr, &m), (what + "vkAllocateMemory").c_str());
  memory_ = UniqueMemory(dev, m);
  check(vkBindBufferMemory(dev, b, m, 0), "vkBindBufferMemory");
  if (map) check(vkMapMemory(dev, m, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory");
  if (!name.empty()) ctx.set_name(VK_OBJECT_TYPE_BUFFER, reinterpret_cast<uint64_t>(b), name);
}

Buffer::~Buffer() = default;

void Buffer::swap(Buffer& o) noexcept {
  std::swap(core_, o.core_);
  std::swap(memory_, o.memory_);
  std::swap(buffer_, o.buffer_);
  std::swap(size_, o.size_);
  std::swap(flags_, o.flags_);
  std::swap(mapped_, o.mapped_);
  std::swap(name_, o.name_);
}

void Buffer::check_range(VkDeviceSize offset, VkDeviceSize bytes, const char* what) const {
  if (!core_) fail(ErrorKind::Internal, std::string(what) + " on an empty Buffer");
  if (offset > size_ || bytes > size_ - offset)
    fail(ErrorKind::Internal, std::string(what) + " of buffer '" + name_ + "': range [" +
                                  std::to_string(offset) + ", " + std::to_string(offset + bytes) +
                                  ") exceeds its size " + std::to_string(size_));
}

void Buffer::upload(std::span<const std::byte> data, VkDeviceSize offset) {
  check_range(offset, data.size(), "upload");
  if (data.empty()) return;
  if (mapped_) {
    std::memcpy(static_cast<std::byte*>(mapped_) + offset, data.data(), data.size());
    return;
  }
  Context ctx(core_);
  Buffer staging(ctx, data.size(), BufferKind::Staging, "staging-upload");
  staging.upload(data, 0);
  ctx.run_now([&](VkCommandBuffer cb) {
    VkBufferCopy region{0, offset, data.size()};
    vkCmdCopyBuffer(cb, staging.handle(), buffer_.get(), 1, &region);
  });
}

void Buffer::download(std::span<std::byte> out, VkDeviceSize offset) const {
  check_range(offset, out.size(), "download");
  if (out.empty()) return;
  if (mapped_) {
    std::memcpy(out.data(), static_cast<const std::byte*>(mapped_) + offset, out.size());
    return;
  }
  Context ctx(core_);
  Buffer staging(ctx, out.size(), BufferKind::Staging, "staging-download");
  ctx.run_now([&](VkCommandBuffer cb) {
    VkBufferCopy region{offset, 0, out.size()};
    vkCmdCopyBuffer(cb, buffer_.get(), staging.handle(), 1, &region);
    auto mb = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
    mb.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    mb.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
    vkCmdPipelineBarrier(cb, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &mb, 0,
                         nullptr, 0, nullptr);
  });
  staging.download(out, 0);
}

void Buffer::fill(uint32_t word, VkDeviceSize offset, VkDeviceSize bytes) {
  if (bytes == VK_WHOLE_SIZE) bytes = size_ - offset;
  check_range(offset, bytes, "fill");
  if (offset % 4 || bytes % 4) fail(ErrorKind::Internal, "fill of buffer '" + name_ + "': unaligned range");
  if (mapped_) {
    auto* p = reinterpret_cast<uint32_t*>(static_cast<std::byte*>(mapped_) + offset);
    for (VkDeviceSize i = 0; i < bytes / 4; ++i) p[i] = word;
    return;
  }
  Context(core_).run_now(
      [&](VkCommandBuffer cb) { vkCmdFillBuffer(cb, buffer_.get(), offset, bytes, word); });
}

TexelView::TexelView(const Context& ctx, const Buffer& buffer, VkDeviceSize offset, VkDeviceSize bytes,
                     VkFormat format)
    : core_(ctx.core()), buffer_(&buffer), offset_(offset), bytes_(bytes) {
  const auto& lim = ctx.info().limits;
  const VkDeviceSize texel = format == VK_FORMAT_R32G32B32A32_SFLOAT   ? 16
                             : format == VK_FORMAT_R16G16B16A16_SFLOAT ? 8
                             : format == VK_FORMAT_R32_SFLOAT          ? 4
                                                                       : 1;
  if (offset % lim.min_texel_offset_alignment || offset + bytes > buffer.size() || bytes % texel ||
      bytes == 0)
    fail(ErrorKind::Internal, "TexelView of buffer '" + buffer.name() + "': bad range offset " +
                                  std::to_string(offset) + " bytes " + std::to_string(bytes));
  if (bytes / texel > lim.max_texel_buffer_elements)
    fail(ErrorKind::Device, "TexelView of buffer '" + buffer.name() + "': " + std::to_string(bytes / texel) +
                                " texels exceed the device limit maxTexelBufferElements = " +
                                std::to_string(lim.max_texel_buffer_elements));
  auto ci = vk_struct<VkBufferViewCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_VIEW_CREATE_INFO);
  ci.buffer = buffer.handle();
  ci.format = format;
  ci.offset = offset;
  ci.range = bytes;
  VkBufferView v = VK_NULL_HANDLE;
  check(vkCreateBufferView(ctx.device(), &ci, nullptr, &v), "vkCreateBufferView");
  view_ = UniqueBufferView(ctx.device(), v);
}

TexelView::~TexelView() = default;

}  // namespace dlsd::rt
