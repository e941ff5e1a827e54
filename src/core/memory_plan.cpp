#include "dlsd/memory_plan.hpp"

#include <algorithm>
#include <map>
#include <numeric>

#include "dlsd/error.hpp"

namespace dlsd {

MemoryPlan::MemoryPlan(uint64_t alignment) : alignment_(alignment) {
  if (alignment == 0) fail(ErrorKind::Internal, "MemoryPlan: alignment 0");
}

int MemoryPlan::add(uint64_t bytes, int first, int last, std::string name) {
  if (solved_) fail(ErrorKind::Internal, "MemoryPlan::add after solve()");
  if (bytes == 0 || first > last)
    fail(ErrorKind::Internal, "MemoryPlan::add '" + name + "': bytes " + std::to_string(bytes) + ", steps [" +
                                  std::to_string(first) + ", " + std::to_string(last) + "]");
  const uint64_t aligned = (bytes + alignment_ - 1) / alignment_ * alignment_;
  items_.push_back({bytes, aligned, first, last, std::move(name)});
  return static_cast<int>(items_.size()) - 1;
}

void MemoryPlan::solve() {
  std::vector<size_t> order(items_.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](size_t a, size_t b) { return items_[a].aligned > items_[b].aligned; });
  std::vector<size_t> placed;
  peak_ = 0;
  for (size_t i : order) {
    Item& it = items_[i];
    // Memory ranges taken by already placed tensors whose lifetimes overlap this one.
    std::vector<std::pair<uint64_t, uint64_t>> busy;
    for (size_t j : placed) {
      const Item& o = items_[j];
      if (o.first <= it.last && it.first <= o.last) busy.emplace_back(o.offset, o.offset + o.aligned);
    }
    std::sort(busy.begin(), busy.end());
    uint64_t at = 0;
    for (const auto& [b, e] : busy) {
      if (at + it.aligned <= b) break;  // fits in the gap before this range
      at = std::max(at, e);
    }
    it.offset = at;
    peak_ = std::max(peak_, at + it.aligned);
    placed.push_back(i);
  }
  solved_ = true;
}

uint64_t MemoryPlan::offset(int id) const {
  if (!solved_) fail(ErrorKind::Internal, "MemoryPlan::offset before solve()");
  return items_.at(static_cast<size_t>(id)).offset;
}

uint64_t MemoryPlan::lower_bound() const {
  std::map<int, int64_t> delta;  // sweep over steps
  for (const auto& it : items_) {
    delta[it.first] += static_cast<int64_t>(it.aligned);
    delta[it.last + 1] -= static_cast<int64_t>(it.aligned);
  }
  int64_t live = 0, best = 0;
  for (const auto& [step, d] : delta) best = std::max(best, live += d);
  return static_cast<uint64_t>(best);
}

uint64_t MemoryPlan::total() const {
  uint64_t s = 0;
  for (const auto& it : items_) s += it.aligned;
  return s;
}

}  // namespace dlsd::rt
