// Minimal row-major image types shared by every module (no dependencies).
// Pixel (x, y) = column x, row y, y pointing down, stored at data[y * stride + x].
#pragma once

#include <cassert>
#include <cstddef>
#include <utility>
#include <vector>

namespace dlsd {

template <class T>
struct ImageView {
  T* data = nullptr;
  int width = 0;
  int height = 0;
  std::ptrdiff_t stride = 0;  // elements per row (>= width)

  ImageView() = default;
  ImageView(T* d, int w, int h, std::ptrdiff_t s = -1)
      : data(d), width(w), height(h), stride(s < 0 ? w : s) {}
  // A mutable view converts to a read-only one.
  template <class U>
  ImageView(const ImageView<U>& o) : data(o.data), width(o.width), height(o.height), stride(o.stride) {}

  bool empty() const { return width <= 0 || height <= 0 || data == nullptr; }
  T& operator()(int x, int y) const {
    assert(x >= 0 && x < width && y >= 0 && y < height);
    return data[y * stride + x];
  }
  T* row(int y) const { return data + y * stride; }
};

// Owning, contiguous image (stride == width).
template <class T>
class Image {
 public:
  Image() = default;
  Image(int w, int h, T fill = T{}) : width_(w), height_(h), data_(std::size_t(w) * std::size_t(h), fill) {}

  int width() const { return width_; }
  int height() const { return height_; }
  bool empty() const { return data_.empty(); }
  std::size_t size() const { return data_.size(); }
  T* data() { return data_.data(); }
  const T* data() const { return data_.data(); }
  T& operator()(int x, int y) {
    assert(x >= 0 && x < width_ && y >= 0 && y < height_);
    return data_[std::size_t(y) * width_ + x];
  }
  const T& operator()(int x, int y) const {
    assert(x >= 0 && x < width_ && y >= 0 && y < height_);
    return data_[std::size_t(y) * width_ + x];
  }
  ImageView<T> view() { return {data_.data(), width_, height_, width_}; }
  ImageView<const T> view() const { return {data_.data(), width_, height_, width_}; }
  std::vector<T>& vec() { return data_; }
  const std::vector<T>& vec() const { return data_; }

 private:
  int width_ = 0;
  int height_ = 0;
  std::vector<T> data_;
};

}  // namespace dlsd
