// Issue 22: the three engines (the naive reference, the CPU engine, the Vulkan UNet) execute the
// one network description of net::architecture(), so a UNet of another depth and other widths
// than DeepLSD's runs on all of them and gives the same fields. Before the description, each
// engine wired four levels by hand and could not run depth 3 or 5 at all.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "../runtime/vk_test.hpp"
#include "dlsd/cpu/backend.hpp"
#include "dlsd/cpu/trainer.hpp"
#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/reference.hpp"
#include "dlsd/vknet/backend.hpp"

namespace dlsd::test {
namespace {

double max_abs(const Image<float>& a, const Image<float>& b) {
  if (a.size() != b.size()) return INFINITY;
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = std::fabs(double(a.data()[i]) - double(b.data()[i]));
    if (!(d == d)) return INFINITY;
    m = std::max(m, d);
  }
  return m;
}

TEST(NetArchitecture, DescribesDepthAndWidths) {
  const auto deeplsd = net::architecture(net::NetConfig::full());
  ASSERT_EQ(deeplsd.size(), 10u);
  EXPECT_EQ(deeplsd[5].prefix, "backbone.deblock3");
  EXPECT_EQ(deeplsd[5].input, net::BlockInput::UpCat);
  EXPECT_EQ(deeplsd[5].from, 4);  // deblock4
  EXPECT_EQ(deeplsd[5].skip, 2);  // block3
  EXPECT_EQ(deeplsd[5].cin, 512);
  EXPECT_EQ(net::parameter_count(net::NetConfig::full()), 8563330);  // facts 1.7
  EXPECT_EQ(net::parameter_count(net::NetConfig::tiny()), 2217730);
  const net::NetConfig d3{{8, 12, 16}, 5.0f};
  const auto a3 = net::architecture(d3);
  ASSERT_EQ(a3.size(), 8u);  // 3 encoder + 3 decoder blocks + 2 heads
  EXPECT_EQ(a3[3].prefix, "backbone.deblock3");
  EXPECT_EQ(a3[3].input, net::BlockInput::Direct);
  EXPECT_EQ(net::min_input_side(d3), 4);
  try {
    net::check_input_size(d3, 3, 40);
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Input);
  }
}

TEST(NetArchitecture, OtherDepthsRunOnAllThreeEngines) {
  auto log = std::make_shared<rt::ValidationLog>();
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> u(0, 1);
  for (const net::NetConfig& cfg :
       {net::NetConfig{{6, 10, 12}, 5.0f}, net::NetConfig{{4, 8, 8, 12, 12}, 4.0f}}) {
    const net::Weights w = net::random_weights(cfg, 29, net::InitKind::Fixture);
    cpu::CpuOptions co;
    co.threads = 2;
    auto cpu_be = cpu::make_cpu_backend(w, co);
    vknet::VulkanOptions vo;
    vo.validation = validation_wanted();
    vo.validation_log = log;
    auto vk_be = vknet::make_vulkan_backend(w, vo);
    auto ref_be = net::make_reference_backend(w);
    for (auto [wd, h] : std::vector<std::pair<int, int>>{{37, 29}, {16, 50}}) {
      Image<float> img(wd, h);
      for (auto& v : img.vec()) v = u(rng);
      const net::Fields want = ref_be->forward(img.view());
      const std::string where =
          std::to_string(cfg.widths.size()) + " levels, " + std::to_string(wd) + "x" + std::to_string(h);
      for (net::Backend* be : {cpu_be.get(), vk_be.get()}) {
        const net::Fields got = be->forward(img.view());
        EXPECT_LT(max_abs(got.df, want.df), 1e-4) << be->name() << ", " << where;
        EXPECT_LT(max_abs(got.af, want.af), 1e-5) << be->name() << ", " << where;
        // A timing per block of the description.
        if (be == cpu_be.get())
          for (const auto& blk : net::architecture(cfg)) {
            const auto t = be->last_timings();
            EXPECT_TRUE(std::any_of(t.begin(), t.end(), [&](const net::LayerTime& l) {
              return l.name == blk.name;
            })) << blk.name;
          }
      }
      // The fields are not flat: the test would not pass with constant outputs.
      double lo = 1e9, hi = -1e9;
      for (float v : want.df.vec()) lo = std::min(lo, double(v)), hi = std::max(hi, double(v));
      EXPECT_GT(hi - lo, 1e-2) << where;
    }
  }
  EXPECT_TRUE(log->empty()) << joined(*log);
}

// The CPU engine's train mode follows the same description: at depth 3 its gradients agree with
// central differences of the loss, for a parameter of every kind of block (pooled encoder input,
// direct decoder input, upsample + skip concat, both heads).
TEST(NetArchitecture, OtherDepthTrainsWithCorrectGradients) {
  const net::NetConfig cfg{{4, 6, 8}, 5.0f};
  net::Weights w = net::random_weights(cfg, 31, net::InitKind::Fixture);
  const int n = 2, h = 12, wd = 16;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<float> img(size_t(n) * h * wd), df(img.size()), af(img.size());
  for (size_t i = 0; i < img.size(); ++i) img[i] = u(rng), df[i] = 6 * u(rng), af[i] = 3 * u(rng);
  const cpu::TrainBatch batch{n, h, wd, img.data(), df.data(), af.data(), nullptr};
  cpu::CpuOptions co;
  co.threads = 1;
  cpu::Trainer t(w, {}, co);
  t.forward_backward(batch);
  const auto grads = t.gradients();
  for (const char* name : {"backbone.block2.0.weight", "backbone.deblock3.3.weight",
                           "backbone.deblock1.0.weight", "df_head.6.bias", "angle_head.3.weight"}) {
    size_t ti = 0;
    while (w.tensors[ti].name != name) ++ti;
    const float g = grads[ti][1 % grads[ti].size()];
    auto loss_at = [&](float delta) {
      net::Weights v = w;
      v.tensors[ti].data[1 % v.tensors[ti].data.size()] += delta;
      cpu::Trainer tv(v, {}, co);
      return tv.forward_backward(batch).total;
    };
    // A step of 1e-3: 1e-2 crosses ReLU kinks (block2: fd -0.0025 for g -0.0050, at depth 4 as
    // well), 1e-3 agrees within 5 % (measured), below it float rounding of the loss takes over.
    const float e = 1e-3f;
    const double fd = (loss_at(e) - loss_at(-e)) / (2.0 * double(e));
    EXPECT_NEAR(double(g), fd, 0.1 * std::fabs(fd) + 3e-4) << name;
  }
}

}  // namespace
}  // namespace dlsd::test
