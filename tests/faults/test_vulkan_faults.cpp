// Issue 11, device faults of the Vulkan backend: an input too large for the device fails with a
// dlsd::Error(Device) that says what it needs (not a bare VK_ERROR_OUT_OF_DEVICE_MEMORY, not a
// crash), and the backend stays usable afterwards; the tile planner (issue 19) keeps every tile
// within the device's budget.
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "../runtime/vk_test.hpp"
#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/tiling.hpp"
#include "dlsd/runtime/device.hpp"
#include "dlsd/vknet/backend.hpp"

namespace dlsd::test {
namespace {

bool have_device() {
  try {
    for (const auto& d : rt::list_devices())
      if (d.has_compute_queue) return true;
  } catch (const Error&) {
  }
  return false;
}

// The rule of the backend's check: the arena is one allocation, so one device-local heap.
uint64_t largest_heap(const rt::DeviceInfo& d) {
  uint64_t any = 0, local = 0;
  for (const auto& h : d.heaps) {
    any = std::max(any, h.size);
    if (h.device_local) local = std::max(local, h.size);
  }
  return local ? local : any;
}

std::unique_ptr<net::Backend> tiny_backend() {
  vknet::VulkanOptions o;
  o.validation = validation_wanted();
  return vknet::make_vulkan_backend(net::random_weights(net::NetConfig::tiny(), 11), o);
}

// A size x size input in one row of memory: every row aliases `row` (stride 0), so a
// 20000 x 20000 request costs 80 kB on the host. The backend must refuse it before reading it.
ImageView<const float> aliased(const std::vector<float>& row, int size) {
  return ImageView<const float>(row.data(), size, size, 0);
}

std::string forward_error(net::Backend& be, ImageView<const float> img, ErrorKind* kind) {
  try {
    be.forward(img);
  } catch (const Error& e) {
    *kind = e.kind();
    return e.what();
  }
  return "";
}

TEST(VulkanFaults, PlannedMemoryOfAHugeInput) {
  // Oracle: the first 64-channel full-resolution activation alone is 64 * 4 B per pixel, and a
  // conv needs its input and output alive together: > 2 * 256 B * 20000^2 = 204.8 GB.
  const auto r = vknet::plan_memory(net::NetConfig::full(), 20000, 20000);
  EXPECT_GT(double(r.activations), 2.0 * 256 * 20000.0 * 20000.0);
  EXPECT_GE(r.activations_no_reuse, r.activations);
  EXPECT_EQ(r.io, uint64_t(20000) * 20000 * 12);
}

TEST(VulkanFaults, HugeInputGivesAClearDeviceErrorAndTheBackendStaysUsable) {
  if (!have_device()) GTEST_SKIP() << "no Vulkan device";
  auto be = tiny_backend();
  const std::vector<float> row(20000, 0.5f);
  ErrorKind kind = ErrorKind::Internal;
  const std::string msg = forward_error(*be, aliased(row, 20000), &kind);
  ASSERT_FALSE(msg.empty()) << "a 20000x20000 forward (> 280 GiB) did not fail";
  EXPECT_EQ(kind, ErrorKind::Device) << msg;
  EXPECT_NE(msg.find("20000x20000"), std::string::npos) << msg;
  EXPECT_NE(msg.find("GiB of device memory"), std::string::npos) << msg;
  EXPECT_NE(msg.find("tiles"), std::string::npos) << msg;
  // Still usable at a small size: the right shape, finite, DF within [0, r].
  Image<float> small(40, 32);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 40; ++x) small(x, y) = (x / 8 + y / 8) % 2 ? 1.0f : 0.0f;
  const net::Fields f = be->forward(small.view());
  ASSERT_EQ(f.df.width(), 40);
  ASSERT_EQ(f.df.height(), 32);
  for (std::size_t i = 0; i < f.df.size(); ++i) {
    ASSERT_TRUE(std::isfinite(f.df.data()[i]) && std::isfinite(f.af.data()[i])) << i;
    ASSERT_GE(f.df.data()[i], 0.0f);
    ASSERT_LE(f.df.data()[i], 5.0f + 1e-4f);
  }
}

TEST(VulkanFaults, TilePlanFitsTheDeviceHeap) {
  if (!have_device()) GTEST_SKIP() << "no Vulkan device";
  const rt::DeviceInfo dev = rt::select_device(rt::list_devices(), "");
  const uint64_t heap = largest_heap(dev);
  if (heap == 0) GTEST_SKIP() << "the device reports no heap";
  const net::NetConfig cfg = net::NetConfig::tiny();
  // The smallest power of two whose untiled plan exceeds the heap (at most 32768: 1.5 TB).
  int side = 512;
  while (side < 32768 && vknet::plan_memory(cfg, side, side).total() <= heap) side *= 2;
  auto be = tiny_backend();
  ASSERT_GT(be->memory_need(side, side), be->default_memory_budget());
  // Oracle: every tile's device-free plan fits what the heap leaves after the weights, and the
  // plan is not needlessly fine (tiles use at least a quarter of it).
  const net::TilePlan plan = net::plan_tiles(side, side, be->default_memory_budget(),
                                             [&](int w, int h) { return be->memory_need(w, h); });
  ASSERT_GT(plan.tiles.size(), 1u);
  for (const auto& t : plan.tiles) EXPECT_LE(be->memory_need(t.w, t.h), be->default_memory_budget());
  EXPECT_GT(plan.need, be->default_memory_budget() / 4);
  std::printf("device %s, heap %.2f GiB: %dx%d in %zu tiles of at most %dx%d\n", dev.name.c_str(),
              double(heap) / 1073741824.0, side, side, plan.tiles.size(), plan.max_w, plan.max_h);
}

}  // namespace
}  // namespace dlsd::test
