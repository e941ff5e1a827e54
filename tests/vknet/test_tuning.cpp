// GPU kernel selection on any Vulkan device (run here on lavapipe): the tiled conv's tile shapes
// from the device limits, the per-device tuning cache (corrupt, stale and wrong-shape files are
// ignored and rewritten), and fp16 storage against fp32 on the shipped model.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <sstream>

#include "../../src/vknet/tuning.hpp"
#include "../runtime/vk_test.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"
#include "dlsd/vknet/backend.hpp"
#include "support/test_paths.hpp"

namespace dlsd::test {
namespace {

namespace fs = std::filesystem;

std::string read_text(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}
void write_text(const fs::path& p, const std::string& t) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << t;
}

// A fresh directory under the build tree's temp dir, removed at the end of the test.
struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name) {
    path = fs::temp_directory_path() / ("dlsd-tuning-" + name + "-" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
};

TEST(TileConfig, FitsTheDeviceLimits) {
  struct Case {
    uint32_t subgroup, invocations, shared, max_y;
  };
  for (const Case c : {Case{8, 1024, 32768, 1024}, Case{32, 1024, 49152, 1024}, Case{64, 1024, 65536, 1024},
                       Case{64, 256, 16384, 256}, Case{16, 128, 4096, 64}, Case{128, 1024, 32768, 1024},
                       Case{0, 64, 2048, 1}}) {
    rt::DeviceInfo d;
    d.subgroup_size = c.subgroup;
    d.limits.max_workgroup_invocations = c.invocations;
    d.limits.max_workgroup_size = {1024, c.max_y, 64};
    d.limits.max_shared_memory = c.shared;
    for (uint32_t px : {1u, 2u, 4u}) {
      const vknet::TileConfig t = vknet::tile_config(d, px);
      SCOPED_TRACE(testing::Message() << "subgroup " << c.subgroup << " invocations " << c.invocations
                                      << " shared " << c.shared << " px " << px);
      EXPECT_LE(t.tw * t.th, c.invocations);
      EXPECT_LE(t.th, c.max_y);
      EXPECT_LE(t.shared_bytes(), c.shared);
      EXPECT_GE(t.tw, 2u);
      EXPECT_GE(t.th, 1u);
      EXPECT_LE(t.px, px);
      if (c.subgroup >= 4 && c.subgroup <= 64) {
        EXPECT_EQ(t.tw, c.subgroup);  // a tile row = a subgroup
      }
    }
  }
  // Enough shared memory: the requested pixels per lane and 256 lanes.
  rt::DeviceInfo d;
  d.subgroup_size = 32;
  d.limits.max_workgroup_invocations = 1024;
  d.limits.max_workgroup_size = {1024, 1024, 64};
  d.limits.max_shared_memory = 49152;
  const vknet::TileConfig t = vknet::tile_config(d, 4);
  EXPECT_EQ(t.tw, 32u);
  EXPECT_EQ(t.th, 8u);
  EXPECT_EQ(t.px, 4u);
}

vknet::TuneEntry entry(vknet::ConvShape s, vknet::ConvVariant v) {
  return {s, v, {{vknet::ConvVariant::Flat8x3c4Ssbo, 2.0}, {v, 1.0}}};
}

TEST(TuningCache, RoundTripsAndRejectsCorruptStaleAndWrongShapes) {
  TempDir dir("cache");
  const fs::path file = dir.path / "t.txt";
  const vknet::ConvShape a{64, 16, 16, 32, 24}, b{1, 1, 16, 64, 48};
  {
    vknet::TuningCache c(file, "key-1");
    std::string why;
    EXPECT_FALSE(c.load(&why));  // missing
    EXPECT_NE(why.find("no file"), std::string::npos) << why;
    c.put(entry(a, vknet::ConvVariant::TiledP2));
    c.put(entry(b, vknet::ConvVariant::Flat8x3c4In1));
    c.put(entry(a, vknet::ConvVariant::TiledP4));  // replaces
    c.save();
  }
  const std::string good = read_text(file);
  {
    vknet::TuningCache c(file, "key-1");
    ASSERT_TRUE(c.load());
    ASSERT_EQ(c.entries().size(), 2u);
    ASSERT_NE(c.find(a), nullptr);
    EXPECT_EQ(c.find(a)->variant, vknet::ConvVariant::TiledP4);
    EXPECT_EQ(c.find(b)->variant, vknet::ConvVariant::Flat8x3c4In1);
    EXPECT_EQ(c.find(b)->ms.size(), 2u);
    EXPECT_EQ(c.find(vknet::ConvShape{64, 16, 16, 32, 25}), nullptr);  // other shapes: not cached
  }
  auto rejected = [&](const std::string& text, const std::string& key, const std::string& reason) {
    write_text(file, text);
    vknet::TuningCache c(file, key);
    std::string why;
    EXPECT_FALSE(c.load(&why)) << reason;
    EXPECT_TRUE(c.entries().empty()) << reason;
    EXPECT_NE(why.find(reason), std::string::npos) << why;
  };
  // Stale: another device / driver / shader build.
  rejected(good, "key-2", "stale");
  // Corrupt: one changed character, a truncated file, garbage, an empty file.
  std::string flipped = good;
  flipped[flipped.find("conv3x3_tiled_p4")] = 'k';
  rejected(flipped, "key-1", "checksum");
  rejected(good.substr(0, good.size() / 2), "key-1", "checksum");
  rejected("\x7f\x45garbage\n", "key-1", "checksum");
  rejected("", "key-1", "checksum");
  // Wrong shapes with a valid checksum: a one-channel shader for 64 channels, a tiled variant
  // name that does not exist, an impossible shape, a shape listed twice.
  auto resigned = [&](const std::string& body) {
    vknet::TuningCache c(dir.path / "sign.txt", "key-1");
    c.save();  // an empty table: take its header, then sign `body` the same way
    const std::string empty = read_text(dir.path / "sign.txt");
    std::string head = empty.substr(0, empty.find("checksum "));
    // Sign via a second cache that holds the entries in `body` is impossible (they are
    // invalid), so recompute the FNV-1a checksum here as the file format defines it.
    const std::string all = head + body;
    uint64_t h = 1469598103934665603ull;
    for (unsigned char ch : all) h = (h ^ ch) * 1099511628211ull;
    char sum[17];
    std::snprintf(sum, sizeof sum, "%016llx", static_cast<unsigned long long>(h));
    return all + "checksum " + sum + "\n";
  };
  EXPECT_TRUE([&] {  // the re-signing helper makes files the cache accepts
    write_text(file, resigned("shape 64 16 16 32 24 conv3x3_tiled_p1\n"));
    vknet::TuningCache c(file, "key-1");
    return c.load();
  }());
  rejected(resigned("shape 64 16 16 32 24 conv3x3_r3c4i1\n"), "key-1", "cannot run");
  rejected(resigned("shape 64 16 16 32 24 conv3x3_tiled_p3\n"), "key-1", "cannot run");
  rejected(resigned("shape 64 1 16 32 24 conv3x3_tiled_p1\n"), "key-1", "cannot run");
  rejected(resigned("shape 64 16 16 32 24 conv3x3\n"), "key-1", "cannot run");  // image stores
  rejected(resigned("shape 64 16 16 32 24 conv3x3_tiled_p1\nshape 64 16 16 32 24 conv3x3_tiled_p2\n"),
           "key-1", "twice");
  rejected(resigned("shape 64 16 16 32 conv3x3_tiled_p1\n"), "key-1", "bad line");
}

TEST(TuningCache, KeyNamesTheDriverAndTheShaders) {
  rt::DeviceInfo d;
  d.name = "gpu";
  d.driver_version = 7;
  d.subgroup_size = 32;
  d.limits.max_workgroup_invocations = 1024;
  d.limits.max_workgroup_size = {1024, 1024, 64};
  d.limits.max_shared_memory = 49152;
  const std::string k = vknet::tuning_key(d, false);
  rt::DeviceInfo newer = d;
  newer.driver_version = 8;
  EXPECT_NE(k, vknet::tuning_key(newer, false));
  EXPECT_NE(k, vknet::tuning_key(d, true));
  EXPECT_NE(k.find("spirv="), std::string::npos);
  EXPECT_EQ(vknet::tuning_file("/c", d, false),
            vknet::tuning_file("/c", newer, false));  // rewritten in place
  EXPECT_NE(vknet::tuning_file("/c", d, false), vknet::tuning_file("/c", d, true));
}

std::unique_ptr<net::Backend> backend(const net::Weights& w, const std::shared_ptr<rt::ValidationLog>& log,
                                      vknet::Tuning t, const fs::path& dir,
                                      vknet::Precision p = vknet::Precision::Auto) {
  vknet::VulkanOptions o;
  o.validation = validation_wanted();
  o.validation_log = log;
  o.tuning = t;
  o.tuning_cache = dir.string();
  o.precision = p;
  return vknet::make_vulkan_backend(w, o);
}

double max_abs(const Image<float>& a, const Image<float>& b) {
  double m = 0;
  for (size_t i = 0; i < a.vec().size(); ++i) m = std::max(m, double(std::fabs(a.vec()[i] - b.vec()[i])));
  return m;
}

TEST(VkTuning, TuneWritesTheCacheAndLaterBackendsUseIt) {
  TempDir dir("backend");
  const net::NetConfig cfg{{8, 12, 8, 8}, 5.0f};
  const net::Weights w = net::random_weights(cfg, 21, net::InitKind::Fixture);
  auto log = std::make_shared<rt::ValidationLog>();
  Image<float> img(37, 29);
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(0, 1);
  for (auto& v : img.vec()) v = u(rng);
  const net::Fields want = backend(w, log, vknet::Tuning::Off, {})->forward(img.view());

  rt::ContextOptions co;
  const rt::DeviceInfo info = rt::Context(co).info();
  const fs::path file = vknet::tuning_file(dir.path, info, false);
  net::Fields tuned;
  {
    auto be = backend(w, log, vknet::Tuning::Retune, dir.path, vknet::Precision::Fp32);
    tuned = be->forward(img.view());
  }
  ASSERT_TRUE(fs::exists(file));
  vknet::TuningCache c(file, vknet::tuning_key(info, false));
  ASSERT_TRUE(c.load());
  // block1.0 (1 -> 8), block1.3 (8 -> 8) at 37x29, ... : one entry per distinct layer shape,
  // each with every candidate timed.
  EXPECT_GE(c.entries().size(), 8u);
  for (const auto& e : c.entries()) {
    EXPECT_EQ(e.ms.size(), 4u);
    EXPECT_TRUE(vknet::variant_fits(e.variant, e.shape));
  }
  EXPECT_LT(max_abs(tuned.df, want.df), 1e-5);
  EXPECT_LT(max_abs(tuned.af, want.af), 1e-5);

  // Cached: the file is used as it is (not rewritten), whatever the variants chosen.
  const std::string text = read_text(file);
  backend(w, log, vknet::Tuning::Cached, dir.path, vknet::Precision::Fp32)->forward(img.view());
  EXPECT_EQ(read_text(file), text);
  // A new size adds its shapes.
  Image<float> other(20, 16);
  backend(w, log, vknet::Tuning::Cached, dir.path, vknet::Precision::Fp32)->forward(other.view());
  vknet::TuningCache c2(file, vknet::tuning_key(info, false));
  ASSERT_TRUE(c2.load());
  EXPECT_GT(c2.entries().size(), c.entries().size());

  // A corrupt file is ignored and rewritten with fresh timings.
  write_text(file, text.substr(0, text.size() - 5) + "junk\n");
  const net::Fields again =
      backend(w, log, vknet::Tuning::Cached, dir.path, vknet::Precision::Fp32)->forward(img.view());
  EXPECT_LT(max_abs(again.df, want.df), 1e-5);
  vknet::TuningCache c3(file, vknet::tuning_key(info, false));
  EXPECT_TRUE(c3.load());
  EXPECT_EQ(c3.entries().size(), c.entries().size());
  // Auto on a CPU implementation never times (the built-in kernels stay): no file is written.
  if (info.is_cpu()) {
    TempDir none("auto");
    backend(w, log, vknet::Tuning::Auto, none.path, vknet::Precision::Fp32)->forward(img.view());
    EXPECT_FALSE(fs::exists(vknet::tuning_file(none.path, info, false)));
  }
  // The report of `deeplsd devices --verbose`.
  const auto lines = vknet::describe_tuning(dir.path.string(), info);
  ASSERT_GE(lines.size(), 2u);
  EXPECT_NE(lines[0].find("layer shapes"), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find("conv3x3_"), std::string::npos) << lines[1];
  EXPECT_TRUE(log->empty()) << joined(*log);
}

}  // namespace
}  // namespace dlsd::test

namespace dlsd::test {
namespace {

// A synthetic indoor-like scene: a few bright rectangles and thin lines on a gradient, so the
// shipped model sees real line structure (DF small near the lines, AF defined there).
Image<float> scene(int w, int h) {
  Image<float> img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img(x, y) = 0.3f + 0.2f * float(x) / float(w);
  auto rect = [&](int x0, int y0, int x1, int y1, float v) {
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) img(x, y) = v;
  };
  rect(w / 8, h / 6, w / 2, h / 2, 0.85f);
  rect(w / 2 + 5, h / 3, w - w / 8, h - h / 6, 0.1f);
  for (int x = 0; x < w; ++x) img(x, (3 * h) / 4 + (x * 7) / w) = 1.0f;  // a slanted thin line
  return img;
}

// fp16 storage of activations and weights (fp32 accumulation) against fp32 on the shipped
// model, the bound docs/vknet.md states: DF within 0.02 px everywhere; AF (compared modulo pi)
// on the line pixels (fp32 DF < 1 px, where the detector reads angles) within 0.005 rad for 99%
// of them and 0.05 rad for all (measured 0.012 px; 0.0014 and 0.032 rad). Away from lines the
// angle is ill-conditioned (up to 0.12 rad off near corners): reported, not bounded. And the two
// differ (fp16 actually ran).
TEST(VkPrecision, Fp16StorageStaysWithinTheStatedBoundOfFp32) {
  rt::ContextOptions co;
  if (!rt::Context(co).info().storage_16bit) GTEST_SKIP() << "no 16-bit storage on this device";
  const net::Weights w = net::load_weights(source_dir() + "/models/deeplsd.dlsd");
  auto log = std::make_shared<rt::ValidationLog>();
  const Image<float> img = scene(160, 120);
  const net::Fields f32 =
      backend(w, log, vknet::Tuning::Off, {}, vknet::Precision::Fp32)->forward(img.view());
  const net::Fields f16 =
      backend(w, log, vknet::Tuning::Off, {}, vknet::Precision::Fp16)->forward(img.view());
  double df_max = 0, af_all = 0;
  std::vector<double> af_line;
  for (size_t i = 0; i < f32.df.vec().size(); ++i) {
    df_max = std::max(df_max, double(std::fabs(f16.df.vec()[i] - f32.df.vec()[i])));
    double da = std::fabs(double(f16.af.vec()[i]) - f32.af.vec()[i]);
    da = std::min(da, M_PI - da);
    af_all = std::max(af_all, da);
    if (f32.df.vec()[i] < 1.0f) af_line.push_back(da);
  }
  ASSERT_GT(af_line.size(), 500u);
  std::sort(af_line.begin(), af_line.end());
  const double p99 = af_line[af_line.size() * 99 / 100];
  std::cout << "fp16 vs fp32 at 160x120: DF max " << df_max << " px; AF on " << af_line.size()
            << " line pixels p99 " << p99 << " max " << af_line.back() << " rad; AF max anywhere " << af_all
            << " rad\n";
  EXPECT_LT(df_max, 0.02);
  EXPECT_LT(p99, 0.005);
  EXPECT_LT(af_line.back(), 0.05);
  EXPECT_GT(df_max, 0.0);  // fp16 storage did round something
  EXPECT_TRUE(log->empty()) << joined(*log);
}

}  // namespace
}  // namespace dlsd::test
