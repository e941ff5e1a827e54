// The whole Vulkan UNet against the PyTorch fixtures of tools/make_net_fixtures.py (the net
// module's): same seeded weights, same input, DF within 1e-3 px and AF within 1e-4 rad.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <random>

#include "../runtime/vk_test.hpp"
#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/reference.hpp"
#include "dlsd/net/tiling.hpp"
#include "dlsd/net/weights_io.hpp"
#include "dlsd/vknet/backend.hpp"
#include "support/test_paths.hpp"

namespace dlsd::test {
namespace {

using json = nlohmann::json;

std::vector<float> read_f32(const std::string& rel) {
  const auto b = net::read_file_bytes(fixture("net/" + rel));
  std::vector<float> v(b.size() / 4);
  std::memcpy(v.data(), b.data(), v.size() * 4);
  return v;
}

double max_abs(const std::vector<float>& a, const std::vector<float>& b) {
  if (a.size() != b.size()) return INFINITY;
  double m = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const double d = std::fabs(double(a[i]) - double(b[i]));
    if (!(d == d)) return INFINITY;
    m = std::max(m, d);
  }
  return m;
}

// The kind of the dlsd::Error that f throws (Internal when it throws none, a mismatch below).
ErrorKind thrown_kind(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.kind();
  }
  return ErrorKind::Internal;
}

// Options with the validation layers on (when wanted), messages into `log`.
vknet::VulkanOptions validated(const std::shared_ptr<rt::ValidationLog>& log) {
  vknet::VulkanOptions o;
  o.validation = validation_wanted();
  o.validation_log = log;
  return o;
}

std::unique_ptr<net::Backend> backend(const net::Weights& w, const std::shared_ptr<rt::ValidationLog>& log) {
  return vknet::make_vulkan_backend(w, validated(log));
}

TEST(VkNet, ForwardMatchesPyTorchFixtures) {
  std::ifstream f(fixture("net/manifest.json"));
  ASSERT_TRUE(f.good()) << "tests/fixtures/net/manifest.json missing";
  const json m = json::parse(f);
  auto log = std::make_shared<rt::ValidationLog>();
  for (const auto& c : m["cases"]) {
    const std::string name = c["name"];
    net::NetConfig cfg;
    for (int i = 0; i < 4; ++i) cfg.widths[static_cast<size_t>(i)] = c["widths"][i].get<int>();
    cfg.r = c["r"].get<float>();
    ASSERT_EQ(c["init"].get<std::string>(), "fixture") << name;
    const net::Weights w = net::random_weights(cfg, c["seed"].get<uint64_t>(), net::InitKind::Fixture);
    const int h = c["height"], wd = c["width"];
    const auto input = read_f32(c["files"]["input"]);
    const auto df = read_f32(c["files"]["df"]), af = read_f32(c["files"]["af"]);
    ASSERT_EQ(input.size(), static_cast<size_t>(h) * wd);
    auto be = backend(w, log);
    const auto t0 = std::chrono::steady_clock::now();
    const net::Fields out = be->forward({input.data(), wd, h});
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    const double edf = max_abs(out.df.vec(), df), eaf = max_abs(out.af.vec(), af);
    std::printf(
        "%-12s %3dx%-3d widths %d..%d: max|DF - torch| = %.2e px, max|AF - torch| = %.2e rad, %.0f ms\n",
        name.c_str(), wd, h, cfg.widths[0], cfg.widths[3], edf, eaf, ms);
    EXPECT_LT(edf, 1e-3) << name;
    EXPECT_LT(eaf, 1e-4) << name;
  }
  EXPECT_TRUE(log->empty()) << joined(*log);
}

TEST(VkNet, SizesChangeAndRepeatAndMatchReference) {
  // Micro widths (not multiples of 8, one of 4): any width works; odd sizes.
  const net::NetConfig cfg{{4, 12, 8, 20}, 5.0f};
  const net::Weights w = net::random_weights(cfg, 3, net::InitKind::Fixture);
  auto log = std::make_shared<rt::ValidationLog>();
  auto be = backend(w, log);
  EXPECT_NE(be->name().find("vulkan:"), std::string::npos);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0, 1);
  for (auto [wd, h] : std::vector<std::pair<int, int>>{{8, 8}, {19, 23}, {8, 8}, {40, 9}}) {
    Image<float> img(wd, h);
    for (auto& v : img.vec()) v = u(rng);
    const net::Fields want = net::reference_forward(w, img.view());
    const net::Fields a = be->forward(img.view());
    const net::Fields b = be->forward(img.view());
    EXPECT_LT(max_abs(a.df.vec(), want.df.vec()), 1e-4) << wd << "x" << h;
    EXPECT_LT(max_abs(a.af.vec(), want.af.vec()), 1e-5) << wd << "x" << h;
    EXPECT_EQ(a.df.vec(), b.df.vec());
    const auto t = be->last_timings();
    EXPECT_FALSE(t.empty());
  }
  EXPECT_TRUE(log->empty()) << joined(*log);
  Image<float> tiny(7, 30);
  EXPECT_EQ(thrown_kind([&] { be->forward(tiny.view()); }), ErrorKind::Input);  // < 8 px: pools to nothing
  Image<float> bad(9, 9);
  bad(3, 4) = NAN;
  EXPECT_EQ(thrown_kind([&] { be->forward(bad.view()); }), ErrorKind::Input);  // a NaN pixel
}

// Discrete-GPU path on lavapipe (force_staging: device buffers unmapped): the input and the
// fields go through persistent staging buffers copied inside the forward's command list. Same
// fields bit for bit as the mapped path, one list with "upload" first and "download" last, over
// size changes and repeats.
TEST(VkNet, StagedUploadsAndDownloadsInTheForwardsCommandList) {
  const net::NetConfig cfg{{4, 12, 8, 20}, 5.0f};
  const net::Weights w = net::random_weights(cfg, 3, net::InitKind::Fixture);
  auto log = std::make_shared<rt::ValidationLog>();
  auto mapped = backend(w, log);
  vknet::VulkanOptions o = validated(log);
  o.force_staging = true;
  auto staged = vknet::make_vulkan_backend(w, o);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0, 1);
  for (auto [wd, h] : std::vector<std::pair<int, int>>{{19, 23}, {19, 23}, {40, 9}, {8, 8}}) {
    Image<float> img(wd, h);
    for (auto& v : img.vec()) v = u(rng);
    const net::Fields a = mapped->forward(img.view()), b = staged->forward(img.view());
    EXPECT_EQ(a.df.vec(), b.df.vec()) << wd << "x" << h;
    EXPECT_EQ(a.af.vec(), b.af.vec()) << wd << "x" << h;
    const auto t = staged->last_timings();
    ASSERT_FALSE(t.empty());
    EXPECT_EQ(t.front().name, "upload");
    EXPECT_EQ(t.back().name, "download");
    EXPECT_NE(mapped->last_timings().front().name, "upload");  // unified memory: no copies
    bool copies = false;
    for (const auto& s : staged->last_stages()) copies |= s.name == "copies-gpu";
    EXPECT_TRUE(copies);
  }
  EXPECT_TRUE(log->empty()) << joined(*log);
}

// Double buffering (issue 24): forwards submitted two at a time (submit / collect) give the
// fields of synchronous forwards bit for bit and in submission order, over size changes, with a
// synchronous forward while one is in flight and a third submission while both slots are busy,
// on the mapped and the staged (discrete-GPU) paths, under synchronization validation. Each
// forward's GPU timestamps lie, on the host clock, between the end of its upload and the end of
// its wait.
TEST(VkNet, TwoForwardsInFlightEqualSynchronousOnes) {
  const net::NetConfig cfg{{4, 12, 8, 20}, 5.0f};
  const net::Weights w = net::random_weights(cfg, 3, net::InitKind::Fixture);
  auto log = std::make_shared<rt::ValidationLog>();
  std::mt19937 rng(21);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<Image<float>> imgs;
  for (auto [wd, h] :
       std::vector<std::pair<int, int>>{{19, 23}, {40, 9}, {19, 23}, {8, 8}, {40, 9}, {33, 17}}) {
    imgs.emplace_back(wd, h);
    for (auto& v : imgs.back().vec()) v = u(rng);
  }
  for (bool staged : {false, true}) {
    vknet::VulkanOptions o = validated(log);
    o.sync_validation = true;
    o.force_staging = staged;
    auto be = vknet::make_vulkan_backend(w, o);
    EXPECT_EQ(be->max_in_flight(), 2);
    std::vector<net::Fields> want;
    for (const auto& im : imgs) want.push_back(be->forward(im.view()));
    std::vector<net::ForwardResult> got(imgs.size());
    be->submit(imgs[0].view());
    be->submit(imgs[1].view());
    EXPECT_EQ(be->pending(), 2u);
    got[0] = be->collect();
    be->submit(imgs[2].view());
    got[1] = be->collect();
    got[3].fields = be->forward(imgs[3].view());  // synchronous, beside image 2 in flight
    be->submit(imgs[4].view());
    be->submit(imgs[5].view());  // both slots busy: image 2 finishes first, kept for collect()
    EXPECT_EQ(be->pending(), 3u);
    got[2] = be->collect();
    got[4] = be->collect();
    got[5] = be->collect();
    EXPECT_EQ(be->pending(), 0u);
    for (size_t i = 0; i < imgs.size(); ++i) {
      EXPECT_EQ(got[i].fields.df.vec(), want[i].df.vec()) << "image " << i << (staged ? " staged" : "");
      EXPECT_EQ(got[i].fields.af.vec(), want[i].af.vec()) << "image " << i << (staged ? " staged" : "");
      if (i == 3) continue;
      std::map<std::string, TimeSpan> span;
      for (const auto& t : got[i].timeline) span[t.name] = t;
      ASSERT_TRUE(span.count("upload") && span.count("wait") && span.count("download") &&
                  span.count("gpu:unet"));
      EXPECT_EQ(span.count("gpu:upload") + span.count("gpu:download"), staged ? 2u : 0u);
      const int64_t tol = 1000000;  // 1 ms for the clock correlation
      EXPECT_LE(span["upload"].end_ns, span["gpu:unet"].begin_ns + tol) << "image " << i;
      EXPECT_LT(span["gpu:unet"].begin_ns, span["gpu:unet"].end_ns) << "image " << i;
      EXPECT_LE(span["gpu:unet"].end_ns, span["wait"].end_ns + tol) << "image " << i;
      if (i == 0 || i == 4) continue;  // one queue: a forward's kernels start after the previous one's
      for (const auto& t : got[i - 1].timeline)
        if (t.name == "gpu:unet") {
          EXPECT_GE(span["gpu:unet"].begin_ns + tol, t.end_ns) << "image " << i;
        }
    }
    EXPECT_EQ(thrown_kind([&] { be->collect(); }), ErrorKind::Internal);  // nothing submitted
  }
  EXPECT_TRUE(log->empty()) << joined(*log);
}

// Collecting a forward waits for that forward only, not for the one submitted after it (the
// runtime reads the timestamps from memory the device wrote them to: lavapipe's
// vkGetQueryPoolResults waits for the whole device to idle): image A's wait ends while image B
// still runs, so the host can work on A's fields beside B's network. One in three tries must
// show it (B runs 0.1-0.5 s; a loaded machine may delay the waiting thread).
TEST(VkNet, CollectingAForwardDoesNotWaitForTheNext) {
  const net::NetConfig cfg{{8, 8, 8, 8}, 5.0f};
  const net::Weights w = net::random_weights(cfg, 5, net::InitKind::Fixture);
  auto log = std::make_shared<rt::ValidationLog>();
  auto be = backend(w, log);
  Image<float> a(32, 32, 0.5f), b(160, 120, 0.25f);
  be->forward(b.view());  // both sizes planned and recorded in both slots first
  be->submit(a.view());
  be->submit(b.view());
  be->collect();
  be->collect();
  double margin_ms = -1e9;
  for (int trial = 0; trial < 3 && margin_ms <= 0; ++trial) {
    be->submit(a.view());
    be->submit(b.view());
    const net::ForwardResult ra = be->collect(), rb = be->collect();
    int64_t a_wait_end = 0, b_gpu_end = 0;
    for (const auto& t : ra.timeline)
      if (t.name == "wait") a_wait_end = t.end_ns;
    for (const auto& t : rb.timeline)
      if (t.name == "gpu:unet") b_gpu_end = t.end_ns;
    margin_ms = static_cast<double>(b_gpu_end - a_wait_end) * 1e-6;
  }
  EXPECT_GT(margin_ms, 0.0) << "collecting A waited until B's kernels ended";
  EXPECT_TRUE(log->empty()) << joined(*log);
}

// The memory budget (Backend::set_memory_budget, the detector's memory_limit) covers every
// forward in flight: two slots hold their buffers only while both fit; below that the second
// forward waits for the first and takes its place, and the fields do not change.
TEST(VkNet, ForwardsInFlightShareTheMemoryBudget) {
  const net::NetConfig cfg{{4, 12, 8, 20}, 5.0f};
  const net::Weights w = net::random_weights(cfg, 3, net::InitKind::Fixture);
  auto log = std::make_shared<rt::ValidationLog>();
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> u(0, 1);
  Image<float> a(48, 40), b(24, 20);
  for (auto& v : a.vec()) v = u(rng);
  for (auto& v : b.vec()) v = u(rng);
  auto be = backend(w, log);
  const net::Fields fa = be->forward(a.view()), fb = be->forward(b.view());
  const uint64_t na = be->memory_need(a.width(), a.height()), nb = be->memory_need(b.width(), b.height());
  for (uint64_t budget : {uint64_t(0), na + nb, na + nb - 1}) {
    auto fresh = backend(w, log);
    fresh->set_memory_budget(budget);
    fresh->submit(a.view());
    EXPECT_EQ(fresh->memory_held(), na);
    fresh->submit(b.view());
    if (budget == 0 || budget == na + nb)
      EXPECT_EQ(fresh->memory_held(), na + nb) << "budget " << budget << ": both slots";
    else
      EXPECT_EQ(fresh->memory_held(), nb) << "budget " << budget << ": the first slot freed";
    EXPECT_EQ(fresh->pending(), 2u);
    const net::ForwardResult ra = fresh->collect(), rb = fresh->collect();
    EXPECT_EQ(ra.fields.df.vec(), fa.df.vec());
    EXPECT_EQ(rb.fields.df.vec(), fb.df.vec());
    EXPECT_EQ(rb.fields.af.vec(), fb.af.vec());
  }
  EXPECT_TRUE(log->empty()) << joined(*log);
}

// Photo-sized inputs: the fixtures above are small, and a bug that appeared only above about
// 420 x 310 pixels (linear_index() of dlsd_tensor.glsl: every grid row after the first wrote
// over the first, so DF/AF were wrong nearly everywhere) went unnoticed. A 32-wide first block
// makes the 2D grids of a real photo; the narrow rest keeps the naive reference fast.
TEST(VkNet, PhotoSizedInputsMatchReference) {
  const net::NetConfig cfg{{32, 8, 8, 12}, 5.0f};
  const net::Weights w = net::random_weights(cfg, 7, net::InitKind::Fixture);
  auto log = std::make_shared<rt::ValidationLog>();
  auto be = backend(w, log);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(0, 1);
  for (auto [wd, h] : std::vector<std::pair<int, int>>{{440, 330}, {1500, 100}}) {
    Image<float> img(wd, h);
    for (auto& v : img.vec()) v = u(rng);
    const net::Fields want = net::reference_forward(w, img.view());
    const net::Fields got = be->forward(img.view());
    EXPECT_LT(max_abs(got.df.vec(), want.df.vec()), 1e-4) << wd << "x" << h;
    EXPECT_LT(max_abs(got.af.vec(), want.af.vec()), 1e-5) << wd << "x" << h;
  }
  EXPECT_TRUE(log->empty()) << joined(*log);
}

// Issue 19: a device whose heap cannot hold an image runs it as tiles (dlsd/net/tiling.hpp)
// whose stitched fields equal the untiled ones, on an odd size (upsampling drift at levels 1 and
// 2) with tiles at every border, and match the reference; the upcat shader samples with the
// whole image's geometry.
TEST(VkNet, TiledForwardOnASmallHeapEqualsUntiled) {
  const net::NetConfig cfg{{8, 8, 8, 8}, 5.0f};
  const net::Weights w = net::random_weights(cfg, 13, net::InitKind::Fixture);
  auto log = std::make_shared<rt::ValidationLog>();
  auto whole_be = backend(w, log);
  vknet::VulkanOptions o = validated(log);
  o.heap_limit = whole_be->memory_need(256, 256) + (uint64_t(4) << 20);  // + the packed weights
  auto small_be = vknet::make_vulkan_backend(w, o);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0, 1);
  Image<float> img(518, 301);
  for (auto& v : img.vec()) v = u(rng);
  const net::TilePlan plan = net::plan_tiles(img.width(), img.height(), small_be->default_memory_budget(),
                                             [&](int tw, int th) { return small_be->memory_need(tw, th); });
  ASSERT_GT(plan.tiles.size(), 2u);
  const net::Fields tiled = net::forward_tiled(*small_be, img.view(), plan);
  const net::Fields whole = whole_be->forward(img.view());
  EXPECT_LE(max_abs(tiled.df.vec(), whole.df.vec()), 1e-6);
  EXPECT_LE(max_abs(tiled.af.vec(), whole.af.vec()), 1e-6);
  const net::Fields want = net::reference_forward(w, img.view());
  EXPECT_LT(max_abs(tiled.df.vec(), want.df.vec()), 1e-4);
  EXPECT_LT(max_abs(tiled.af.vec(), want.af.vec()), 1e-5);
  // The untiled image does not fit the small heap: the backend refuses it before allocating.
  EXPECT_EQ(thrown_kind([&] { small_be->forward(img.view()); }), ErrorKind::Device);
  EXPECT_TRUE(log->empty()) << joined(*log);
}

TEST(VkNet, MemoryPlanReusesActivations) {
  for (auto cfg : {net::NetConfig::full(), net::NetConfig::tiny()}) {
    const auto r = vknet::plan_memory(cfg, 512, 512);
    EXPECT_LT(r.activations, r.activations_no_reuse / 2);
    // At least the two largest simultaneous full-resolution tensors (block1 skip + a decoder
    // conv input) must fit.
    EXPECT_GT(r.activations, 2ull * 512 * 512 * cfg.widths[0] * 4);
    // Weights: the parameter count in fp32 plus packing padding (< 10 %).
    const double params = static_cast<double>(net::parameter_count(cfg)) * 4;
    EXPECT_GT(static_cast<double>(r.weights), params * 0.9);
    EXPECT_LT(static_cast<double>(r.weights), params * 1.1);
  }
}

TEST(VkNet, MissingDeviceIsADeviceError) {
  const net::Weights w = net::random_weights(net::NetConfig{{4, 4, 4, 4}, 5.0f}, 1);
  try {
    vknet::make_vulkan_backend(w, "no-such-device-xyz");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.kind(), ErrorKind::Device);
  }
}

}  // namespace
}  // namespace dlsd::test
