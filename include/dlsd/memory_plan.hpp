// Activation memory planning (used by the Vulkan and CPU engines): tensors with known sizes and lifetimes (first and last step
// that uses them) are packed into one arena so that tensors whose lifetimes do not overlap
// share memory. Greedy "largest first, lowest fitting offset" placement, the usual heuristic
// for static DNN memory plans; the result is checked in tests against a brute-force
// overlap test and against the lower bound max_t(sum of live sizes).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace dlsd {

class MemoryPlan {
 public:
  // Every offset is a multiple of `alignment` (storage/texel offset alignment of the device).
  explicit MemoryPlan(uint64_t alignment = 256);

  // Registers a tensor used from step `first` to step `last` (inclusive); returns its id.
  int add(uint64_t bytes, int first, int last, std::string name = {});
  // Places every tensor; call once after the last add().
  void solve();

  uint64_t offset(int id) const;
  uint64_t bytes(int id) const { return items_.at(static_cast<size_t>(id)).bytes; }
  const std::string& name(int id) const { return items_.at(static_cast<size_t>(id)).name; }
  int size() const { return static_cast<int>(items_.size()); }
  // Arena size needed (after solve()).
  uint64_t peak() const { return peak_; }
  // max over steps of the summed (aligned) sizes of live tensors: no plan can beat it.
  uint64_t lower_bound() const;
  // Sum of all (aligned) sizes: what allocating every tensor separately would cost.
  uint64_t total() const;

 private:
  struct Item {
    uint64_t bytes, aligned;
    int first, last;
    std::string name;
    uint64_t offset = 0;
  };
  uint64_t alignment_;
  std::vector<Item> items_;
  uint64_t peak_ = 0;
  bool solved_ = false;
};

}  // namespace dlsd::rt
