// The naive reference: each layer against hand-computed oracles, the whole network against the
// PyTorch fixtures of tools/make_net_fixtures.py (DF within 1e-3 px, AF within 1e-4 rad).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/reference.hpp"
#include "dlsd/net/weights_io.hpp"
#include "support/test_paths.hpp"

using namespace dlsd::net;
using dlsd::net::ref::NCHW;
using json = nlohmann::json;

namespace {

std::vector<float> read_f32(const std::string& rel) {
  const auto b = read_file_bytes(dlsd::test::fixture("net/" + rel));
  std::vector<float> v(b.size() / 4);
  std::memcpy(v.data(), b.data(), v.size() * 4);
  return v;
}

json manifest() {
  std::ifstream f(dlsd::test::fixture("net/manifest.json"));
  return json::parse(f);
}

NCHW random_nchw(int n, int c, int h, int w, std::mt19937& rng) {
  NCHW x(n, c, h, w);
  std::uniform_real_distribution<float> u(-1, 1);
  for (auto& v : x.data) v = u(rng);
  return x;
}

Tensor random_tensor(const std::string& name, std::vector<int64_t> shape, std::mt19937& rng) {
  Tensor t{name, std::move(shape), {}};
  t.data.resize(size_t(t.numel()));
  std::uniform_real_distribution<float> u(-1, 1);
  for (auto& v : t.data) v = u(rng);
  return t;
}

double max_abs_diff(const float* a, const float* b, size_t n) {
  double m = 0;
  for (size_t i = 0; i < n; ++i) m = std::max(m, std::fabs(double(a[i]) - double(b[i])));
  return m;
}

NetConfig config_of(const json& c) {
  NetConfig cfg;
  for (int i = 0; i < 4; ++i) cfg.widths[i] = c["widths"][i].get<int>();
  cfg.r = c["r"].get<float>();
  return cfg;
}

}  // namespace

TEST(NetReferenceLayers, Conv2dMatchesDirectSum) {
  // Oracle: the definition with explicit bounds checks (zero padding), in double.
  std::mt19937 rng(1);
  for (auto [n, cin, cout, h, w, k] : std::vector<std::array<int, 6>>{
           {1, 1, 3, 5, 7, 3}, {2, 3, 2, 1, 1, 3}, {1, 4, 5, 6, 2, 1}, {1, 2, 2, 9, 3, 3}}) {
    const NCHW x = random_nchw(n, cin, h, w, rng);
    const Tensor wt = random_tensor("w", {cout, cin, k, k}, rng), b = random_tensor("b", {cout}, rng);
    const NCHW y = ref::conv2d(x, wt, b);
    ASSERT_EQ(y.c, cout);
    double err = 0;
    for (int in = 0; in < n; ++in)
      for (int co = 0; co < cout; ++co)
        for (int yy = 0; yy < h; ++yy)
          for (int xx = 0; xx < w; ++xx) {
            double s = b.data[size_t(co)];
            for (int ci = 0; ci < cin; ++ci)
              for (int ky = 0; ky < k; ++ky)
                for (int kx = 0; kx < k; ++kx) {
                  const int sy = yy + ky - k / 2, sx = xx + kx - k / 2;
                  if (sy < 0 || sy >= h || sx < 0 || sx >= w) continue;
                  s += double(wt.data[((size_t(co) * cin + ci) * k + ky) * k + kx]) * x.at(in, ci, sy, sx);
                }
            err = std::max(err, std::fabs(s - y.at(in, co, yy, xx)));
          }
    EXPECT_LT(err, 1e-5) << "n=" << n << " cin=" << cin << " cout=" << cout << " h=" << h << " w=" << w
                         << " k=" << k;
  }
}

TEST(NetReferenceLayers, ReluBnPoolConcat) {
  NCHW x(1, 2, 3, 5);
  for (size_t i = 0; i < x.size(); ++i) x.data[i] = float(i) - 10;
  NCHW r = x;
  ref::relu_inplace(r);
  EXPECT_EQ(r.at(0, 0, 0, 0), 0.0f);
  EXPECT_EQ(r.at(0, 1, 2, 4), 19.0f);
  // BN: y = gamma (x - mean) / sqrt(var + eps) + beta.
  const Tensor g{"g", {2}, {2, 1}}, be{"b", {2}, {1, 0}}, m{"m", {2}, {3, -1}}, v{"v", {2}, {4, 0}};
  NCHW bn = x;
  ref::batchnorm_inplace(bn, g, be, m, v);
  EXPECT_NEAR(bn.at(0, 0, 1, 2), 2 * (-3 - 3) / std::sqrt(4 + 1e-5) + 1, 1e-5);
  EXPECT_NEAR(bn.at(0, 1, 0, 0), (5 + 1) / std::sqrt(1e-5), 1e-2);
  // Pool floors 3x5 to 1x2.
  const NCHW p = ref::avgpool2(x);
  ASSERT_EQ(p.h, 1);
  ASSERT_EQ(p.w, 2);
  EXPECT_FLOAT_EQ(p.at(0, 1, 0, 1), (17 + 18 + 22 + 23 - 40) / 4.0f);
  // Concat order [a, b].
  const NCHW c = ref::concat_channels(p, ref::avgpool2(r));
  ASSERT_EQ(c.c, 4);
  EXPECT_EQ(c.at(0, 1, 0, 1), p.at(0, 1, 0, 1));
  EXPECT_EQ(c.at(0, 2, 0, 0), 0.0f);
}

TEST(NetReferenceLayers, BilinearAlignCornersFalse) {
  // Values from torch.nn.functional.interpolate(mode='bilinear', align_corners=False):
  // [0, 1] -> size 4 gives [0, 0.25, 0.75, 1]; [0, 1, 2] -> size 7 gives
  // src = (d + 0.5) * 3/7 - 0.5.
  NCHW x(1, 1, 1, 2);
  x.data = {0, 1};
  const NCHW y = ref::upsample_bilinear(x, 1, 4);
  EXPECT_FLOAT_EQ(y.data[0], 0.0f);
  EXPECT_FLOAT_EQ(y.data[1], 0.25f);
  EXPECT_FLOAT_EQ(y.data[2], 0.75f);
  EXPECT_FLOAT_EQ(y.data[3], 1.0f);
  NCHW x3(1, 1, 3, 1);
  x3.data = {0, 1, 2};
  const NCHW y7 = ref::upsample_bilinear(x3, 7, 1);
  for (int d = 0; d < 7; ++d) {
    const double src = std::clamp((d + 0.5) * 3.0 / 7.0 - 0.5, 0.0, 2.0);
    EXPECT_NEAR(y7.data[size_t(d)], src, 1e-6) << d;
  }
  // Same size is the identity; upsample_concat puts the upsampled tensor first.
  std::mt19937 rng(2);
  const NCHW a = random_nchw(1, 3, 4, 5, rng);
  EXPECT_EQ(ref::upsample_bilinear(a, 4, 5).data, a.data);
  const NCHW skip = random_nchw(1, 2, 9, 11, rng);
  const NCHW uc = ref::upsample_concat(a, skip);
  ASSERT_EQ(uc.c, 5);
  EXPECT_EQ(uc.at(0, 3, 8, 10), skip.at(0, 0, 8, 10));
  EXPECT_EQ(uc.at(0, 0, 0, 0), a.at(0, 0, 0, 0));  // corner: src clamps to 0
}

TEST(NetReferenceLayers, OutputTransforms) {
  NCHW h(1, 1, 1, 3);
  h.data = {0, 1, -2};
  const auto df = ref::df_transform(h, 5.0f);
  EXPECT_FLOAT_EQ(df.data()[0], 5.0f);
  EXPECT_FLOAT_EQ(df.data()[1], 5.0f * std::exp(-1.0f));
  const auto af = ref::af_transform(h);
  EXPECT_FLOAT_EQ(af.data()[0], float(M_PI / 2));
  EXPECT_NEAR(af.data()[2], M_PI / (1 + std::exp(2.0)), 1e-6);
}

TEST(NetReferenceFixtures, SeededWeightsMatchPython) {
  const json m = manifest();
  const auto tw = random_weights(NetConfig::tiny(), 11, InitKind::Fixture);
  const auto pw = random_weights(NetConfig::tiny(), 11, InitKind::PyTorch);
  for (const auto& [name, vals] : m["spot_values_tiny_seed11"].items()) {
    const bool pt = name.starts_with("pytorch:");
    const Tensor& t = pt ? pw.at(name.substr(8)) : tw.at(name);
    const size_t last = pt ? 7 : t.data.size() - 1;
    EXPECT_EQ(t.data[0], vals[0].get<float>()) << name;
    EXPECT_EQ(t.data[last], vals[1].get<float>()) << name;
  }
  // The .dlsd written by Python (fp16) decodes to the fp16-rounded seeded weights.
  const auto& mf = m["micro_fp16"];
  WeightDtype dt{};
  const Weights py = load_weights(dlsd::test::fixture("net/" + mf["file"].get<std::string>()), &dt);
  EXPECT_EQ(dt, WeightDtype::F16);
  Weights cpp = random_weights(py.config, mf["seed"].get<uint64_t>(), InitKind::Fixture);
  round_to_fp16(cpp);
  ASSERT_EQ(py.tensors.size(), cpp.tensors.size());
  for (size_t i = 0; i < py.tensors.size(); ++i) EXPECT_EQ(py.tensors[i].data, cpp.tensors[i].data) << i;
  // The two writers agree byte for byte.
  EXPECT_EQ(serialize_weights(random_weights(py.config, mf["seed"].get<uint64_t>(), InitKind::Fixture),
                              WeightDtype::F16),
            read_file_bytes(dlsd::test::fixture("net/" + mf["file"].get<std::string>())));
}

TEST(NetReferenceFixtures, ForwardMatchesPyTorch) {
  const json m = manifest();
  for (const auto& c : m["cases"]) {
    const std::string name = c["name"];
    const NetConfig cfg = config_of(c);
    const Weights w = random_weights(cfg, c["seed"].get<uint64_t>(), InitKind::Fixture);
    const int h = c["height"], wd = c["width"];
    auto input = read_f32(c["files"]["input"]);
    ASSERT_EQ(input.size(), size_t(h) * wd);
    const auto df = read_f32(c["files"]["df"]), af = read_f32(c["files"]["af"]);
    ref::Trace trace;
    const NCHW x = ref::from_image({input.data(), wd, h});
    const auto t0 = std::chrono::steady_clock::now();
    const auto [ydf, yaf] = ref::forward_nchw(w, x, &trace);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    ASSERT_EQ(ydf.size(), df.size());
    const double edf = max_abs_diff(ydf.data.data(), df.data(), df.size());
    const double eaf = max_abs_diff(yaf.data.data(), af.data(), af.size());
    std::printf(
        "%-12s %3dx%-3d widths %d..%d: max|DF - torch| = %.2e px, max|AF - torch| = %.2e rad, %.0f ms\n",
        name.c_str(), wd, h, cfg.widths[0], cfg.widths[3], edf, eaf, ms);
    EXPECT_LT(edf, 1e-3) << name;
    EXPECT_LT(eaf, 1e-4) << name;
    if (c.contains("trace")) {
      for (const auto& [lname, info] : c["trace"].items()) {
        const NCHW& mine = trace.get(lname);
        const auto want = read_f32(info["file"]);
        ASSERT_EQ(mine.size(), want.size()) << lname;
        EXPECT_EQ((std::vector<int>{mine.n, mine.c, mine.h, mine.w}), info["shape"].get<std::vector<int>>());
        double scale = 1e-3;
        for (float v : want) scale = std::max(scale, double(std::fabs(v)));
        EXPECT_LT(max_abs_diff(mine.data.data(), want.data(), want.size()), 1e-5 * scale)
            << name << " " << lname;
      }
    }
    // The Backend wrapper gives the same fields.
    auto be = make_reference_backend(w);
    EXPECT_EQ(be->name(), "reference");
    EXPECT_TRUE(be->last_timings().empty());
    const Fields f = be->forward({input.data(), wd, h});
    ASSERT_EQ(f.df.width(), wd);
    ASSERT_EQ(f.df.height(), h);
    EXPECT_EQ(f.df.vec(), std::vector<float>(ydf.data.begin(), ydf.data.end()));
    EXPECT_EQ(f.af.vec(), std::vector<float>(yaf.data.begin(), yaf.data.end()));
    const auto times = be->last_timings();
    ASSERT_EQ(times.size(), trace.layers.size());
    EXPECT_EQ(times.front().name, "block1");
    EXPECT_EQ(times.back().name, "af");
    for (const auto& t : times) EXPECT_GE(t.ms, 0.0);
  }
}

TEST(NetReferenceFixtures, BatchEqualsSingles) {
  const Weights w = random_weights(NetConfig{{4, 8, 16, 32}, 5.0f}, 9, InitKind::Fixture);
  std::mt19937 rng(3);
  NCHW a = random_nchw(1, 1, 11, 13, rng), b = random_nchw(1, 1, 11, 13, rng);
  NCHW ab(2, 1, 11, 13);
  std::copy(a.data.begin(), a.data.end(), ab.data.begin());
  std::copy(b.data.begin(), b.data.end(), ab.data.begin() + std::ptrdiff_t(a.size()));
  const auto [df, af] = ref::forward_nchw(w, ab);
  const auto [dfb, afb] = ref::forward_nchw(w, b);
  ASSERT_EQ(df.n, 2);
  EXPECT_EQ(std::vector<float>(df.data.begin() + std::ptrdiff_t(dfb.size()), df.data.end()), dfb.data);
  EXPECT_EQ(std::vector<float>(af.data.begin() + std::ptrdiff_t(afb.size()), af.data.end()), afb.data);
  EXPECT_EQ(ref::df_transform(df, 1.0f, 1).vec().size(), size_t(11 * 13));
}

TEST(NetReferenceFixtures, RejectsBadInput) {
  const Weights w = random_weights(NetConfig{{4, 8, 16, 32}, 5.0f}, 1);
  std::vector<float> img(7 * 20, 0.5f);
  auto kind = [](const std::function<void()>& f) {
    try {
      f();
    } catch (const dlsd::Error& e) {
      return e.kind();
    }
    return dlsd::ErrorKind::Internal;  // none thrown: a mismatch below
  };
  EXPECT_EQ(kind([&] { reference_forward(w, {img.data(), 20, 7}); }), dlsd::ErrorKind::Input);  // < 8 rows
  img[3] = NAN;
  EXPECT_EQ(kind([&] { reference_forward(w, {img.data(), 10, 14}); }), dlsd::ErrorKind::Input);
  EXPECT_EQ(kind([&] { reference_forward(w, {}); }), dlsd::ErrorKind::Usage);
}
