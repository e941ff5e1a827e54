// Command lists: barriers between dependent dispatches, timestamps, resubmission, teardown.
#include <gtest/gtest.h>

#include <numeric>
#include <optional>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd_shaders_runtime_tests/spirv.hpp"
#include "vk_test.hpp"

namespace dlsd::test {
namespace {

struct ShiftPush {
  uint32_t n;
};
static_assert(sizeof(ShiftPush) == 4, "mirrors shift_add.comp's push block");

rt::Kernel shift_kernel(const rt::Context& ctx) {
  return rt::Kernel(
      ctx, shaders::shift_add(),
      {"shift_add", {rt::Binding::StorageBuffer, rt::Binding::StorageBuffer}, 4, {64, 1, 1}, {}});
}

// steps dispatches ping-ponging between a and b; the expected result after s steps is
// x[(i + s) % n] + s.
void record_chain(rt::CommandList& cl, const rt::Kernel& k, const rt::Buffer& a, const rt::Buffer& b,
                  uint32_t n, int steps) {
  for (int s = 0; s < steps; ++s) {
    const rt::Buffer& src = s % 2 ? b : a;
    const rt::Buffer& dst = s % 2 ? a : b;
    cl.dispatch(k, {rt::Arg::in(src), rt::Arg::out(dst)}, ShiftPush{n}, k.groups_for(n),
                "step" + std::to_string(s));
  }
}

TEST_F(VkTest, ChainOfDependentDispatchesWithAutomaticBarriers) {
  const uint32_t n = 1001;
  const int steps = 9;
  std::vector<uint32_t> x(n);
  std::iota(x.begin(), x.end(), 0u);
  rt::Buffer a(ctx, n * 4), b(ctx, n * 4);
  a.upload(std::span<const uint32_t>(x));
  rt::Kernel k = shift_kernel(ctx);
  rt::CommandList cl(ctx);
  record_chain(cl, k, a, b, n, steps);
  EXPECT_EQ(cl.barrier_count(), static_cast<size_t>(steps - 1));
  cl.run();
  std::vector<uint32_t> y(n);
  (steps % 2 ? b : a).download(std::span<uint32_t>(y));
  for (uint32_t i = 0; i < n; ++i) ASSERT_EQ(y[i], x[(i + steps) % n] + steps) << i;

  // Timestamps: one entry per dispatch, labelled, non-negative.
  if (ctx.info().limits.timestamp_period_ns > 0) {
    ASSERT_EQ(cl.timings().size(), static_cast<size_t>(steps));
    EXPECT_EQ(cl.timings()[3].label, "step3");
    for (const auto& t : cl.timings()) EXPECT_GE(t.ms, 0.0);
  }

  // Resubmitting the same recording runs the chain again from the current contents.
  a.upload(std::span<const uint32_t>(x));
  cl.run();
  (steps % 2 ? b : a).download(std::span<uint32_t>(y));
  EXPECT_EQ(y[0], x[steps % n] + steps);
  EXPECT_THROW(cl.dispatch(k, {rt::Arg::in(a), rt::Arg::out(b)}, ShiftPush{n}, {1, 1, 1}), Error);
  cl.reset();
  EXPECT_EQ(cl.dispatch_count(), 0u);
}

// Uploads and downloads as copies inside the command list (persistent staging buffers): staging
// -> device, dispatches, device -> staging, one submission, resubmitted with new host data; the
// copies get barriers against the dispatches (checked by synchronization validation) and
// timestamps like dispatches.
TEST(VkCopy, StagingCopiesInTheSameCommandListAsTheKernels) {
  auto log = std::make_shared<rt::ValidationLog>();
  rt::ContextOptions o = validated_options(log);
  o.force_staging = true;
  rt::Context ctx(o);
  const uint32_t n = 777;
  rt::Buffer in(ctx, n * 4, rt::BufferKind::Staging, "in"), out(ctx, n * 4, rt::BufferKind::Staging, "out");
  rt::Buffer a(ctx, n * 4, rt::BufferKind::Device, "a"), b(ctx, n * 4, rt::BufferKind::Device, "b");
  ASSERT_FALSE(a.mapped());
  ASSERT_NE(in.data(), nullptr);
  rt::Kernel k = shift_kernel(ctx);
  rt::CommandList cl(ctx);
  cl.copy(in, 0, a, 0, n * 4, "upload");
  record_chain(cl, k, a, b, n, 3);  // a -> b -> a -> b
  cl.copy(b, 0, out, 0, n * 4, "download");
  EXPECT_EQ(cl.barrier_count(), 4u);  // upload | step0 | step1 | step2 | download
  for (uint32_t round = 0; round < 2; ++round) {
    auto* x = reinterpret_cast<uint32_t*>(in.data());
    for (uint32_t i = 0; i < n; ++i) x[i] = i * 3 + round;
    cl.run();
    const auto* y = reinterpret_cast<const uint32_t*>(out.data());
    for (uint32_t i = 0; i < n; ++i) ASSERT_EQ(y[i], x[(i + 3) % n] + 3) << i << " round " << round;
  }
  if (ctx.info().limits.timestamp_period_ns > 0) {
    ASSERT_EQ(cl.timings().size(), 5u);
    EXPECT_EQ(cl.timings().front().label, "upload");
    EXPECT_EQ(cl.timings().back().label, "download");
  }
  EXPECT_THROW(cl.copy(in, 4, a, 0, n * 4), Error);  // past the end of the source
  EXPECT_TRUE(log->empty()) << joined(*log);
}

TEST_F(VkTest, IndependentDispatchesNeedNoBarrier) {
  rt::Buffer a(ctx, 1024), b(ctx, 1024), c(ctx, 1024);
  rt::Kernel k = shift_kernel(ctx);
  rt::CommandList cl(ctx);
  cl.dispatch(k, {rt::Arg::in(a), rt::Arg::out(b)}, ShiftPush{256}, k.groups_for(256));
  cl.dispatch(k, {rt::Arg::in(a), rt::Arg::out(c)}, ShiftPush{256}, k.groups_for(256));  // reads a again
  EXPECT_EQ(cl.barrier_count(), 0u);
  cl.dispatch(k, {rt::Arg::in(c), rt::Arg::out(a)}, ShiftPush{256}, k.groups_for(256));  // RAW on c, WAR on a
  EXPECT_EQ(cl.barrier_count(), 1u);
  cl.run();
}

// Without barriers the same chain is a read-after-write hazard: the synchronization validation
// reports it (lavapipe happens to run dispatches one after another, so the values alone
// cannot show the bug on this machine).
TEST(Runtime, ChainWithoutBarriersIsReportedAsHazard) {
  auto log = std::make_shared<rt::ValidationLog>();
  rt::Context ctx(validated_options(log, /*sync=*/true));
  if (!ctx.validation_enabled()) GTEST_SKIP() << "VK_LAYER_KHRONOS_validation not installed";
  const uint32_t n = 256;
  rt::Buffer a(ctx, n * 4), b(ctx, n * 4);
  a.fill(0);
  rt::Kernel k = shift_kernel(ctx);
  rt::CommandList cl(ctx, {.auto_barriers = false, .timestamps = true});
  record_chain(cl, k, a, b, n, 3);
  EXPECT_EQ(cl.barrier_count(), 0u);
  cl.run();
  const auto msgs = log->messages();
  bool hazard = false;
  for (const auto& m : msgs)
    hazard |=
        m.find("SYNC-HAZARD-READ") != std::string::npos || m.find("SYNC-HAZARD-WRITE") != std::string::npos;
  EXPECT_TRUE(hazard) << joined(*log);
}

// Objects may be dropped in any order: the device lives until the last one is gone.
TEST(Runtime, TeardownOrderIsSafe) {
  auto log = std::make_shared<rt::ValidationLog>();
  std::optional<rt::Context> ctx(std::in_place, validated_options(log));
  auto buf = std::make_unique<rt::Buffer>(*ctx, 1024);
  auto view = std::make_unique<rt::TexelView>(*ctx, *buf, 0, 1024);
  auto k = std::make_unique<rt::Kernel>(shift_kernel(*ctx));
  auto cl = std::make_unique<rt::CommandList>(*ctx);
  cl->dispatch(*k, {rt::Arg::in(*buf), rt::Arg::out(*buf)}, ShiftPush{1}, {1, 1, 1});
  cl->submit();  // still pending while everything goes away
  ctx.reset();   // the Context handle first: every object keeps working
  view.reset();
  cl.reset();  // the destructor waits for the pending submission
  k.reset();
  buf.reset();  // the last user: the device and instance go now
  EXPECT_TRUE(log->empty()) << joined(*log);

  // Move-assignment releases the old handles before the old device reference.
  rt::Buffer b;
  {
    rt::Context c2(validated_options(log));
    b = rt::Buffer(c2, 64);
    b = rt::Buffer(c2, 128);
  }
  EXPECT_EQ(b.size(), 128u);
  b = rt::Buffer();
  EXPECT_TRUE(log->empty()) << joined(*log);
}

}  // namespace
}  // namespace dlsd::test
