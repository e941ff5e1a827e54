// Runtime features one tiny shader at a time: buffers, push constants, specialization
// constants, bounds, texel buffers, dispatch checks, invalid SPIR-V.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd_shaders_runtime_tests/spirv.hpp"
#include "vk_test.hpp"

namespace dlsd::test {
namespace {

struct AddPush {
  uint32_t count;
  float scale;
  float offset;
};
static_assert(sizeof(AddPush) == 12, "mirrors add_push.comp's push block");

rt::Kernel add_kernel(const rt::Context& ctx, uint32_t local = 64) {
  return rt::Kernel(ctx, shaders::add_push(),
                    {"add_push",
                     {rt::Binding::StorageBuffer, rt::Binding::StorageBuffer},
                     sizeof(AddPush),
                     {local, 1, 1},
                     {}});
}

TEST_F(VkTest, BufferRoundTripMapped) {
  std::vector<float> in(1000);
  std::iota(in.begin(), in.end(), -3.5f);
  rt::Buffer b(ctx, in.size() * 4, rt::BufferKind::Device, "roundtrip");
  b.upload(std::span<const float>(in));
  std::vector<float> out(in.size());
  b.download(std::span<float>(out));
  EXPECT_EQ(in, out);
  // Sub-range.
  std::vector<float> part(10);
  b.download(std::span<float>(part), 40);
  EXPECT_EQ(part[0], in[10]);
  EXPECT_THROW(b.download(std::span<float>(part), 4000 - 8), Error);
}

TEST(Runtime, BufferRoundTripThroughStaging) {
  auto log = std::make_shared<rt::ValidationLog>();
  auto o = validated_options(log);
  o.force_staging = true;
  rt::Context ctx(o);
  std::vector<uint32_t> in(333);
  std::iota(in.begin(), in.end(), 7u);
  rt::Buffer b(ctx, in.size() * 4);
  EXPECT_FALSE(b.mapped());
  b.upload(std::span<const uint32_t>(in));
  std::vector<uint32_t> out(in.size());
  b.download(std::span<uint32_t>(out));
  EXPECT_EQ(in, out);
  b.fill(0xdeadbeefu, 8, 16);
  b.download(std::span<uint32_t>(out));
  EXPECT_EQ(out[1], in[1]);
  EXPECT_EQ(out[2], 0xdeadbeefu);
  EXPECT_EQ(out[5], 0xdeadbeefu);
  EXPECT_EQ(out[6], in[6]);
  EXPECT_TRUE(log->empty()) << joined(*log);
}

TEST_F(VkTest, PushConstantsAndNonMultipleCounts) {
  rt::Kernel k = add_kernel(ctx);
  for (uint32_t n : {1u, 63u, 64u, 65u, 1000u, 4097u}) {
    std::vector<float> x(n + 5);
    std::iota(x.begin(), x.end(), 0.0f);
    rt::Buffer bx(ctx, x.size() * 4), by(ctx, x.size() * 4);
    bx.upload(std::span<const float>(x));
    by.fill(0x7fc00000u);  // NaN sentinel: elements past `count` must stay untouched
    rt::CommandList cl(ctx);
    const AddPush p{n, 2.0f, -1.0f};
    cl.dispatch(k, {rt::Arg::in(bx), rt::Arg::out(by)}, p, k.groups_for(n));
    cl.run();
    std::vector<float> y(x.size());
    by.download(std::span<float>(y));
    for (uint32_t i = 0; i < n; ++i) ASSERT_EQ(y[i], 2.0f * x[i] - 1.0f) << "n=" << n << " i=" << i;
    for (uint32_t i = n; i < y.size(); ++i) ASSERT_TRUE(std::isnan(y[i])) << "n=" << n << " i=" << i;
  }
}

TEST_F(VkTest, SpecializationConstants) {
  const uint32_t n = 77;
  rt::Kernel k(ctx, shaders::spec_fill(),
               {"spec_fill",
                {rt::Binding::StorageBuffer},
                0,
                {32, 1, 1},
                {rt::SpecConstant::u32(3, n), rt::SpecConstant::i32(4, -3), rt::SpecConstant::f32(5, 0.25f),
                 rt::SpecConstant::u32(6, 1)}});
  rt::Buffer by(ctx, 100 * 4);
  by.fill(0);
  rt::CommandList cl(ctx);
  cl.dispatch(k, {rt::Arg::out(by)}, k.groups_for(n));
  cl.run();
  std::vector<float> y(100);
  by.download(std::span<float>(y));
  for (uint32_t i = 0; i < n; ++i) ASSERT_EQ(y[i], -3.0f * static_cast<float>(i) + 0.25f + 1000.0f) << i;
  EXPECT_EQ(y[n], 0.0f);
  EXPECT_THROW(
      rt::Kernel(ctx, shaders::spec_fill(),
                 {"bad", {rt::Binding::StorageBuffer}, 0, {32, 1, 1}, {rt::SpecConstant::u32(1, 1)}}),
      Error);
}

TEST_F(VkTest, TexelBuffersRgba32f) {
  const uint32_t n = 37;  // texels
  std::vector<float> x(n * 4);
  std::iota(x.begin(), x.end(), 1.0f);
  rt::Buffer b(ctx, 2 * 64 * 16);
  b.upload(std::span<const float>(x));
  rt::TexelView src(ctx, b, 0, n * 16), dst(ctx, b, 64 * 16, n * 16);
  struct P {
    uint32_t n;
  } p{n};
  rt::Kernel k(
      ctx, shaders::texel_copy(),
      {"texel_copy", {rt::Binding::UniformTexelBuffer, rt::Binding::StorageTexelBuffer}, 4, {8, 1, 1}, {}});
  rt::CommandList cl(ctx);
  cl.dispatch(k, {rt::Arg::in(src), rt::Arg::out(dst)}, p, k.groups_for(n));
  cl.run();
  std::vector<float> y(n * 4);
  b.download(std::span<float>(y), 64 * 16);
  for (size_t i = 0; i < y.size(); ++i) ASSERT_EQ(y[i], 2.0f * x[i]) << i;
  EXPECT_THROW(rt::TexelView(ctx, b, 4, 16), Error);  // misaligned offset
}

// Texel buffers of photo-sized tensors (millions of texels, views at an offset): the UNet's
// activations are this large, and the small case above would not show a size limit.
TEST_F(VkTest, LargeTexelBuffersAtAnOffset) {
  for (const uint32_t n : {(1u << 20) - 5, (1u << 20) + 3, 3u << 20}) {
    const uint64_t off = 256 * 16;  // a multiple of every minTexelBufferOffsetAlignment
    std::vector<float> x(size_t(n) * 4);
    for (size_t i = 0; i < x.size(); ++i) x[i] = float(i % 100003);
    rt::Buffer b(ctx, off + 2ull * n * 16);
    b.upload(std::span<const float>(x), off);
    rt::TexelView src(ctx, b, off, uint64_t(n) * 16), dst(ctx, b, off + uint64_t(n) * 16, uint64_t(n) * 16);
    rt::Kernel k(ctx, shaders::texel_copy(),
                 {"texel_copy",
                  {rt::Binding::UniformTexelBuffer, rt::Binding::StorageTexelBuffer},
                  4,
                  {64, 1, 1},
                  {}});
    struct P {
      uint32_t n;
    } p{n};
    rt::CommandList cl(ctx);
    cl.dispatch(k, {rt::Arg::in(src), rt::Arg::out(dst)}, p, k.groups_for(n));
    cl.run();
    std::vector<float> y(x.size());
    b.download(std::span<float>(y), off + uint64_t(n) * 16);
    size_t bad = 0, first = 0;
    for (size_t i = 0; i < y.size(); ++i)
      if (y[i] != 2.0f * x[i] && bad++ == 0) first = i;
    EXPECT_EQ(bad, 0u) << n << " texels: first wrong float " << first << " (texel " << first / 4 << ")";
  }
}

TEST_F(VkTest, DispatchChecksItsContract) {
  rt::Kernel k = add_kernel(ctx);
  rt::Buffer a(ctx, 256), b(ctx, 256);
  rt::CommandList cl(ctx);
  const AddPush p{64, 1, 0};
  auto expect_error = [](auto&& f, const char* what) {
    try {
      f();
      ADD_FAILURE() << "no error for " << what;
    } catch (const Error& e) {
      EXPECT_EQ(e.kind(), ErrorKind::Internal);
      EXPECT_NE(std::string(e.what()).find("add_push"), std::string::npos) << e.what();
    }
  };
  expect_error([&] { cl.dispatch(k, {rt::Arg::in(a)}, p, {1, 1, 1}); }, "binding count");
  expect_error(
      [&] {
        cl.dispatch(k, {rt::Arg::in(a), rt::Arg::out(b)}, uint32_t{3}, {1, 1, 1});
      },
      "push size");
  expect_error([&] { cl.dispatch(k, {rt::Arg::in(a), rt::Arg::out(b)}, p, {0, 1, 1}); }, "zero groups");
  const uint32_t too_many = ctx.info().limits.max_workgroup_count[0] + 1u;
  if (too_many != 0)
    expect_error([&] { cl.dispatch(k, {rt::Arg::in(a), rt::Arg::out(b)}, p, {too_many, 1, 1}); }, "limit");
  rt::TexelView v(ctx, a, 0, 256);
  expect_error([&] { cl.dispatch(k, {rt::Arg::in(v), rt::Arg::out(b)}, p, {1, 1, 1}); }, "kind");
  EXPECT_EQ(cl.dispatch_count(), 0u);
  EXPECT_THROW(add_kernel(ctx, 100000), Error);  // local size beyond the device limit
}

TEST_F(VkTest, InvalidSpirvIsAClearError) {
  const rt::KernelDesc desc{"broken", {rt::Binding::StorageBuffer}, 0, {64, 1, 1}, {}};
  auto message = [&](std::span<const uint32_t> code) -> std::string {
    try {
      rt::Kernel k(ctx, code, desc);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  };
  const std::vector<uint32_t> garbage = {0x12345678u, 1, 2, 3, 4, 5, 6};
  EXPECT_NE(message(garbage).find("invalid SPIR-V for kernel 'broken': bad magic"), std::string::npos)
      << message(garbage);
  EXPECT_NE(message({}).find("invalid SPIR-V"), std::string::npos);
  auto good = shaders::spec_fill();
  const std::vector<uint32_t> truncated(good.begin(), good.begin() + static_cast<long>(good.size() / 2));
  EXPECT_NE(message(truncated).find("invalid SPIR-V"), std::string::npos) << message(truncated);
}

}  // namespace
}  // namespace dlsd::test
