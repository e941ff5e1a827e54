#include "dlsd/memory_plan.hpp"

#include <gtest/gtest.h>

#include <random>

#include "dlsd/error.hpp"

namespace dlsd::test {
namespace {

// Oracle: no two tensors that are alive at the same step share a byte, every offset is
// aligned, and the arena holds them all.
void expect_valid(const MemoryPlan& p, uint64_t align, const std::vector<std::pair<int, int>>& life) {
  for (int i = 0; i < p.size(); ++i) {
    EXPECT_EQ(p.offset(i) % align, 0u);
    EXPECT_LE(p.offset(i) + p.bytes(i), p.peak());
    for (int j = i + 1; j < p.size(); ++j) {
      const bool live_together = life[i].first <= life[j].second && life[j].first <= life[i].second;
      const bool share = p.offset(i) < p.offset(j) + p.bytes(j) && p.offset(j) < p.offset(i) + p.bytes(i);
      EXPECT_FALSE(live_together && share) << "tensors " << i << " and " << j;
    }
  }
  EXPECT_GE(p.peak(), p.lower_bound());
  EXPECT_LE(p.peak(), p.total());
}

TEST(MemoryPlan, ChainReusesMemory) {
  // A layer chain: tensor t lives from step t to t+1 (produced, then consumed).
  MemoryPlan p(256);
  std::vector<std::pair<int, int>> life;
  for (int t = 0; t < 10; ++t) {
    p.add(1000, t, t + 1);
    life.emplace_back(t, t + 1);
  }
  p.solve();
  expect_valid(p, 256, life);
  EXPECT_EQ(p.peak(), 2u * 1024u);  // two live tensors at a time, 1000 -> 1024 aligned
}

TEST(MemoryPlan, RandomLifetimes) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 50; ++trial) {
    const uint64_t align = 16u << (trial % 4);
    MemoryPlan p(align);
    std::vector<std::pair<int, int>> life;
    const int n = 1 + static_cast<int>(rng() % 30);
    for (int i = 0; i < n; ++i) {
      const int a = static_cast<int>(rng() % 20), len = static_cast<int>(rng() % 6);
      p.add(1 + rng() % 5000, a, a + len);
      life.emplace_back(a, a + len);
    }
    p.solve();
    expect_valid(p, align, life);
    // Greedy placement is not optimal, but on these small cases it stays near the bound.
    EXPECT_LE(p.peak(), 2 * p.lower_bound()) << "trial " << trial;
  }
}

TEST(MemoryPlan, RejectsBadInput) {
  MemoryPlan p;
  EXPECT_THROW(p.add(0, 0, 1), Error);
  EXPECT_THROW(p.add(10, 3, 1), Error);
  EXPECT_THROW(p.offset(0), Error);
}

}  // namespace
}  // namespace dlsd::test
