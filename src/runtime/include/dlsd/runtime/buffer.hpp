// Device buffers: device-local storage (mapped directly where memory is unified, else filled
// and read back through staging buffers) and RGBA32F texel views of them.
#pragma once

#include <vulkan/vulkan.h>

#include <cstddef>
#include <memory>
#include <span>
#include <string>
#include <utility>

#include "dlsd/runtime/context.hpp"
#include "dlsd/runtime/handle.hpp"

namespace dlsd::rt {

enum class BufferKind {
  Device,   // device-local; host-visible (mapped) only where memory is unified
  Staging,  // host-visible, for uploads and downloads
};

class Buffer {
 public:
  Buffer() = default;
  // `bytes` > 0. Usage always includes storage, uniform/storage texel and transfer src/dst.
  Buffer(const Context& ctx, VkDeviceSize bytes, BufferKind kind = BufferKind::Device,
         const std::string& name = {});
  Buffer(Buffer&&) noexcept = default;
  // Swap-based so that the old handles die before the old device reference.
  Buffer& operator=(Buffer&& o) noexcept {
    Buffer old(std::move(o));
    swap(old);
    return *this;
  }
  void swap(Buffer& o) noexcept;
  ~Buffer();

  VkBuffer handle() const { return buffer_.get(); }
  VkDeviceSize size() const { return size_; }
  bool mapped() const { return mapped_ != nullptr; }
  // The mapped bytes (host-visible buffers only; nullptr otherwise): persistent staging buffers
  // are filled and read in place, without a copy through a temporary.
  std::byte* data() const { return static_cast<std::byte*>(mapped_); }
  const std::string& name() const { return name_; }

  // Copies host data into [offset, offset + data.size()) / out of it; stages when unmapped.
  // Waits for completion: call between command-list submissions, never during one.
  void upload(std::span<const std::byte> data, VkDeviceSize offset = 0);
  void download(std::span<std::byte> out, VkDeviceSize offset = 0) const;
  template <typename T>
  void upload(std::span<const T> data, VkDeviceSize offset = 0) {
    upload(std::as_bytes(data), offset);
  }
  template <typename T>
  void download(std::span<T> out, VkDeviceSize offset = 0) const {
    download(std::as_writable_bytes(out), offset);
  }
  // Fills [offset, offset+bytes) with a 32-bit pattern (vkCmdFillBuffer; offset/bytes % 4 == 0).
  void fill(uint32_t word, VkDeviceSize offset = 0, VkDeviceSize bytes = VK_WHOLE_SIZE);

 private:
  void check_range(VkDeviceSize offset, VkDeviceSize bytes, const char* what) const;

  // Declaration order = reverse destruction order: buffer, memory, then the device reference.
  std::shared_ptr<detail::DeviceCore> core_;  // keeps the device alive (see context.hpp)
  UniqueMemory memory_;
  UniqueBuffer buffer_;
  VkDeviceSize size_ = 0;
  VkMemoryPropertyFlags flags_ = 0;
  void* mapped_ = nullptr;
  std::string name_;
};

// A byte range of a buffer, bound as a storage buffer.
struct BufferRange {
  const Buffer* buffer = nullptr;
  VkDeviceSize offset = 0;
  VkDeviceSize bytes = VK_WHOLE_SIZE;
};

// A VkBufferView over a range of a buffer (RGBA32F by default: one texel = 4 floats). Used as
// a uniform texel buffer (texelFetch) or a storage texel buffer (imageLoad/imageStore).
class TexelView {
 public:
  TexelView() = default;
  TexelView(const Context& ctx, const Buffer& buffer, VkDeviceSize offset, VkDeviceSize bytes,
            VkFormat format = VK_FORMAT_R32G32B32A32_SFLOAT);
  TexelView(TexelView&&) noexcept = default;
  TexelView& operator=(TexelView&& o) noexcept {
    TexelView old(std::move(o));
    std::swap(core_, old.core_);
    std::swap(view_, old.view_);
    std::swap(buffer_, old.buffer_);
    std::swap(offset_, old.offset_);
    std::swap(bytes_, old.bytes_);
    return *this;
  }
  ~TexelView();

  VkBufferView handle() const { return view_.get(); }
  const Buffer* buffer() const { return buffer_; }
  VkDeviceSize offset() const { return offset_; }
  VkDeviceSize bytes() const { return bytes_; }

 private:
  std::shared_ptr<detail::DeviceCore> core_;
  UniqueBufferView view_;
  const Buffer* buffer_ = nullptr;
  VkDeviceSize offset_ = 0;
  VkDeviceSize bytes_ = 0;
};

}  // namespace dlsd::rt
