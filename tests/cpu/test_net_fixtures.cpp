// The CPU backend against the net module's PyTorch forward fixtures (tests/fixtures/net/, made by
// tools/make_net_fixtures.py with net::random_weights): real head width 64, tiny and full widths.
// Skips when those fixtures are absent.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dlsd/cpu/backend.hpp"
#include "dlsd/net/architecture.hpp"
#include "support/test_paths.hpp"

namespace dlsd::cpu {
namespace {

std::vector<float> read_f32(const std::string& path, std::size_t n) {
  std::ifstream f(path, std::ios::binary);
  std::vector<float> v(n);
  f.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * sizeof(float)));
  EXPECT_TRUE(bool(f)) << path;
  return v;
}

TEST(CpuNetFixtures, ForwardMatchesPyTorch) {
  const std::string manifest = dlsd::test::fixture("net/manifest.json");
  if (!std::filesystem::exists(manifest)) GTEST_SKIP() << "net fixtures absent";
  const auto m = nlohmann::json::parse(std::ifstream(manifest));
  int done = 0;
  for (const auto& c : m.at("cases")) {
    if (c.at("init") != "fixture") continue;
    net::NetConfig cfg;
    for (int i = 0; i < 4; ++i) cfg.widths[std::size_t(i)] = c.at("widths")[std::size_t(i)].get<int>();
    cfg.r = c.at("r").get<float>();
    const int h = c.at("height"), w = c.at("width");
    const std::size_t hw = std::size_t(h) * w;
    const auto wts = net::random_weights(cfg, c.at("seed").get<uint64_t>(), net::InitKind::Fixture);
    const auto dir = dlsd::test::fixture("net/");
    const auto in = read_f32(dir + c.at("files").at("input").get<std::string>(), hw);
    const auto df = read_f32(dir + c.at("files").at("df").get<std::string>(), hw);
    const auto af = read_f32(dir + c.at("files").at("af").get<std::string>(), hw);
    for (const std::size_t wino : {std::size_t(128 * 128), std::size_t(1)}) {
      CpuOptions o;
      o.winograd_min_pixels = wino;  // default, and Winograd on every layer
      auto be = make_cpu_backend(wts, o);
      const net::Fields f = be->forward(ImageView<const float>(in.data(), w, h));
      double edf = 0, eaf = 0;
      for (std::size_t i = 0; i < hw; ++i) {
        edf = std::max(edf, double(std::abs(f.df.data()[i] - df[i])));
        eaf = std::max(eaf, double(std::abs(f.af.data()[i] - af[i])));
      }
      const std::string name = c.at("name");
      EXPECT_LT(edf, 1e-3) << name;
      EXPECT_LT(eaf, 1e-4) << name;
      std::printf("%s%s: max |dDF| %.3g px, max |dAF| %.3g rad\n", name.c_str(),
                  wino == 1 ? " (winograd)" : "", edf, eaf);
      ++done;
    }
  }
  EXPECT_GT(done, 0);
}

}  // namespace
}  // namespace dlsd::cpu
