// Architecture description, random init and the .dlsd weight format.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"

using namespace dlsd::net;

namespace {

// Runs f and returns the dlsd::Error message (fails the test if nothing / something else is thrown).
template <class F>
std::string error_of(F&& f, dlsd::ErrorKind kind = dlsd::ErrorKind::Input) {
  try {
    f();
  } catch (const dlsd::Error& e) {
    EXPECT_EQ(int(e.kind()), int(kind)) << e.what();
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "unexpected exception " << e.what();
    return {};
  }
  ADD_FAILURE() << "no exception";
  return {};
}

const NetConfig kMicro{{4, 8, 16, 32}, 5.0f};

}  // namespace

TEST(NetArchitecture, StateDictMatchesFacts) {
  // Facts 2: 144 entries with num_batches_tracked, 124 without; names and shapes of the table.
  const auto full = expected_tensors(NetConfig::full(), true);
  ASSERT_EQ(full.size(), 144u);
  EXPECT_EQ(expected_tensors(NetConfig::full()).size(), 124u);
  EXPECT_EQ(full[0].name, "backbone.block1.0.weight");
  EXPECT_EQ(full[0].shape, (std::vector<int64_t>{64, 1, 3, 3}));
  EXPECT_EQ(full[6].name, "backbone.block1.2.num_batches_tracked");
  EXPECT_TRUE(full[6].shape.empty());
  EXPECT_EQ(full[7].name, "backbone.block1.3.weight");
  EXPECT_EQ(full.back().name, "angle_head.6.bias");
  const auto find = [&](const std::string& n) {
    for (const auto& t : full)
      if (t.name == n) return t.shape;
    return std::vector<int64_t>{-1};
  };
  EXPECT_EQ(find("backbone.deblock3.0.weight"), (std::vector<int64_t>{256, 512, 3, 3}));
  EXPECT_EQ(find("backbone.deblock3.3.weight"), (std::vector<int64_t>{128, 256, 3, 3}));
  EXPECT_EQ(find("backbone.deblock1.0.weight"), (std::vector<int64_t>{64, 128, 3, 3}));
  EXPECT_EQ(find("backbone.block4.5.running_var"), (std::vector<int64_t>{512}));
  EXPECT_EQ(find("df_head.6.weight"), (std::vector<int64_t>{1, 64, 1, 1}));
  // Facts 1.7 parameter counts.
  EXPECT_EQ(parameter_count(NetConfig::full()), 8563330);
  EXPECT_EQ(parameter_count(NetConfig::tiny()), 2217730);
  // Tiny heads read 32 channels but are 64 wide inside.
  for (const auto& t : expected_tensors(NetConfig::tiny())) {
    if (t.name == "df_head.0.weight") {
      EXPECT_EQ(t.shape, (std::vector<int64_t>{64, 32, 3, 3}));
    }
  }
}

TEST(NetArchitecture, DetectConfig) {
  for (const auto& c : {NetConfig::full(), NetConfig::tiny(), kMicro}) {
    const auto w = random_weights(c, 1);
    EXPECT_EQ(detect_config(w.tensors), c);
  }
  std::vector<Tensor> none;
  EXPECT_NE(error_of([&] { detect_config(none); }).find("backbone.block1.0.weight"), std::string::npos);
}

TEST(NetArchitecture, RandomInitLikePyTorch) {
  const auto w = random_weights(NetConfig::tiny(), 7);
  validate_weights(w);
  const auto& c = w.at("backbone.block2.0.weight");  // fan_in = 32 * 9
  const double b = 1 / std::sqrt(288.0);
  double mn = 1, mx = -1, sum = 0;
  for (float v : c.data) mn = std::min<double>(mn, v), mx = std::max<double>(mx, v), sum += v;
  EXPECT_GE(mn, -b);
  EXPECT_LE(mx, b);
  EXPECT_LT(mn, -0.98 * b);
  EXPECT_GT(mx, 0.98 * b);
  EXPECT_NEAR(sum / c.data.size(), 0.0, 0.01 * b);
  for (float v : w.at("df_head.2.weight").data) EXPECT_EQ(v, 1.0f);
  for (float v : w.at("df_head.2.bias").data) EXPECT_EQ(v, 0.0f);
  for (float v : w.at("df_head.5.running_mean").data) EXPECT_EQ(v, 0.0f);
  for (float v : w.at("df_head.5.running_var").data) EXPECT_EQ(v, 1.0f);
  // Seeds are deterministic and distinct.
  EXPECT_EQ(random_weights(NetConfig::tiny(), 7).tensors[0].data, w.tensors[0].data);
  EXPECT_NE(random_weights(NetConfig::tiny(), 8).tensors[0].data, w.tensors[0].data);
  EXPECT_NE(error_of([&] { (void)w.at("nope"); }).find("'nope'"), std::string::npos);
}

TEST(NetWeightsIo, Fp16Conversion) {
  EXPECT_EQ(float_to_half(1.0f), 0x3C00);
  EXPECT_EQ(float_to_half(-2.0f), 0xC000);
  EXPECT_EQ(float_to_half(65504.0f), 0x7BFF);
  EXPECT_EQ(float_to_half(65520.0f), 0x7C00);  // rounds to inf
  EXPECT_EQ(float_to_half(std::ldexp(1.0f, -24)), 0x0001);
  EXPECT_EQ(float_to_half(std::ldexp(1.0f, -25)), 0x0000);             // tie to even
  EXPECT_EQ(float_to_half(1.0f + std::ldexp(1.0f, -11)), 0x3C00);      // tie to even (down)
  EXPECT_EQ(float_to_half(1.0f + 3 * std::ldexp(1.0f, -11)), 0x3C02);  // tie to even (up)
  EXPECT_TRUE(std::isnan(half_to_float(float_to_half(std::numeric_limits<float>::quiet_NaN()))));
  // Every finite half round-trips exactly.
  for (uint32_t h = 0; h < 0x10000; ++h) {
    if ((h & 0x7C00) == 0x7C00) continue;
    ASSERT_EQ(float_to_half(half_to_float(uint16_t(h))), h) << h;
  }
  // Rounding error bound for normal values: half an ulp (2^-11 relative).
  for (float v : {0.1f, 3.14159f, -123.456f, 1e-3f})
    EXPECT_LE(std::fabs(half_to_float(float_to_half(v)) - v), std::fabs(v) * 0x1p-11f);
}

TEST(NetWeightsIo, Crc32MatchesZlib) {
  const char* s = "123456789";
  EXPECT_EQ(crc32({reinterpret_cast<const uint8_t*>(s), 9}), 0xCBF43926u);
}

TEST(NetWeightsIo, RoundTripFp32AndFp16) {
  const auto w = random_weights(kMicro, 3, InitKind::Fixture);
  WeightDtype dt{};
  const auto a = parse_weights(serialize_weights(w, WeightDtype::F32), "a", &dt);
  EXPECT_EQ(dt, WeightDtype::F32);
  EXPECT_EQ(a.config, w.config);
  ASSERT_EQ(a.tensors.size(), w.tensors.size());
  for (size_t i = 0; i < a.tensors.size(); ++i) {
    EXPECT_EQ(a.tensors[i].name, w.tensors[i].name);
    EXPECT_EQ(a.tensors[i].shape, w.tensors[i].shape);
    EXPECT_EQ(a.tensors[i].data, w.tensors[i].data);
  }
  auto w16 = w;
  round_to_fp16(w16);
  const auto bytes16 = serialize_weights(w, WeightDtype::F16);
  EXPECT_LT(bytes16.size(), serialize_weights(w, WeightDtype::F32).size() * 0.6);
  const auto b = parse_weights(bytes16, "b", &dt);
  EXPECT_EQ(dt, WeightDtype::F16);
  for (size_t i = 0; i < b.tensors.size(); ++i) EXPECT_EQ(b.tensors[i].data, w16.tensors[i].data);

  const auto dir = std::filesystem::temp_directory_path() / "dlsd_test_weights";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "w.dlsd").string();
  std::filesystem::remove(path);
  save_weights(path, w, WeightDtype::F32);
  EXPECT_EQ(load_weights(path).tensors[5].data, w.tensors[5].data);
  error_of([&] { save_weights(path, w); }, dlsd::ErrorKind::Usage);  // no silent overwrite
  save_weights(path, w, WeightDtype::F16, true);
  EXPECT_EQ(load_weights(path).tensors[5].data, w16.tensors[5].data);
  std::filesystem::remove_all(dir);
}

TEST(NetWeightsIo, RejectsBadFiles) {
  const auto w = random_weights(kMicro, 4);
  const auto good = serialize_weights(w);
  auto contains = [](const std::string& msg, const char* part) {
    return msg.find(part) != std::string::npos ? ::testing::AssertionSuccess()
                                               : ::testing::AssertionFailure() << msg;
  };
  {  // wrong magic
    auto b = good;
    b[0] = 'X';
    EXPECT_TRUE(contains(error_of([&] { parse_weights(b, "f.dlsd"); }), "wrong magic"));
  }
  // Truncation at every kind of place (header, table, data, checksum).
  for (size_t n : {size_t(0), size_t(5), size_t(40), size_t(100), good.size() / 2, good.size() - 1})
    EXPECT_TRUE(contains(error_of([&] {
                           parse_weights({good.data(), n}, "f.dlsd");
                         }),
                         n < 8 ? "magic" : "truncated"))
        << n;
  {  // one flipped bit in the data
    auto b = good;
    b[good.size() / 2] ^= 0x10;
    EXPECT_TRUE(contains(error_of([&] { parse_weights(b, "f.dlsd"); }), "checksum"));
  }
  {  // trailing garbage
    auto b = good;
    b.push_back(0);
    EXPECT_TRUE(contains(error_of([&] { parse_weights(b, "f.dlsd"); }), "unexpected bytes"));
  }
  // Validation of content: NaN, wrong shape, wrong name, negative variance.
  {
    auto bad = w;
    bad.tensors[3].data[2] = std::numeric_limits<float>::quiet_NaN();
    EXPECT_TRUE(contains(error_of([&] { serialize_weights(bad); }), "NaN"));
  }
  {
    auto bad = w;
    bad.tensors[0].shape = {4, 1, 9, 1};
    EXPECT_TRUE(contains(error_of([&] { serialize_weights(bad); }), "shape [4,1,9,1]"));
  }
  {
    auto bad = w;
    bad.tensors[1].name = "backbone.block1.0.bais";
    EXPECT_TRUE(contains(error_of([&] { serialize_weights(bad); }), "bais"));
  }
  {
    auto bad = w;
    for (auto& t : bad.tensors)
      if (t.name == "df_head.5.running_var") t.data[0] = -1;
    EXPECT_TRUE(contains(error_of([&] { serialize_weights(bad); }), "negative"));
  }
  // A header field set to `v` and the file re-checksummed, so only that field is wrong.
  auto with_header = [&good](std::size_t offset, auto v) {
    auto b = good;
    std::memcpy(b.data() + offset, &v, sizeof v);
    const uint32_t crc = crc32({b.data(), b.size() - 4});
    std::memcpy(b.data() + b.size() - 4, &crc, 4);
    return b;
  };
  {  // header widths that disagree with the table
    const auto b = with_header(16, int32_t{8});
    EXPECT_TRUE(contains(error_of([&] { parse_weights(b, "f.dlsd"); }), "expected [8,1,3,3]"));
  }
  {  // an unknown training frame code
    const auto b = with_header(56, uint32_t{7});
    EXPECT_TRUE(contains(error_of([&] { parse_weights(b, "f.dlsd"); }), "training frame"));
  }
  EXPECT_TRUE(contains(error_of([&] { load_weights("/nonexistent/x.dlsd"); }), "/nonexistent/x.dlsd"));
}

TEST(NetWeightsIo, TrainingFrameRoundTrips) {
  auto w = random_weights(kMicro, 5);
  EXPECT_EQ(parse_weights(serialize_weights(w), "a").frame, LineFrame::PixelCenter);
  w.frame = LineFrame::Pytlsd;
  const auto b = serialize_weights(w);
  EXPECT_EQ(b[56], 1) << "offset 56 of the header (docs/net.md)";
  EXPECT_EQ(parse_weights(b, "b").frame, LineFrame::Pytlsd);
}

TEST(NetWeightsIo, MakeWeightsReorders) {
  auto w = random_weights(kMicro, 5);
  auto shuffled = w.tensors;
  std::reverse(shuffled.begin(), shuffled.end());
  const auto m = make_weights(kMicro, shuffled, "x");
  for (size_t i = 0; i < w.tensors.size(); ++i) EXPECT_EQ(m.tensors[i].name, w.tensors[i].name);
  shuffled.pop_back();
  EXPECT_NE(error_of([&] { make_weights(kMicro, shuffled, "x"); }).find("absent"), std::string::npos);
}
