// GT file format: round trip within the documented quantization, atomic write, clear errors.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/gt/gt_io.hpp"

namespace {

namespace fs = std::filesystem;
using namespace dlsd::gt;

fs::path temp_dir() {
  const fs::path d = fs::temp_directory_path() /
                     ("dlsd_gt_io_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                      "_" + std::to_string(std::random_device{}()));
  fs::create_directories(d);
  return d;
}

TEST(GtIo, RoundTripWithinQuantization) {
  const int w = 37, h = 23;
  GtFields f{dlsd::Image<float>(w, h), dlsd::Image<float>(w, h), dlsd::Image<std::uint8_t>(w, h),
             dlsd::Image<std::uint8_t>(w, h), 16.0f};
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> ud(0.0f, 16.0f), ua(0.0f, float(std::numbers::pi));
  for (std::size_t i = 0; i < f.df.size(); ++i) {
    f.df.data()[i] = ud(rng);
    f.af.data()[i] = ua(rng);
    f.count.data()[i] = std::uint8_t(i % 101);
    f.hits.data()[i] = std::uint8_t(i % 7);
  }
  f.df(0, 0) = 0.0f;
  f.df(1, 0) = 16.0f;
  f.af(2, 0) = std::nextafter(float(std::numbers::pi), 0.0f);  // wraps to 0 (same angle mod pi)
  const fs::path dir = temp_dir();
  const std::string path = (dir / "x.gt.png").string();
  save_gt(path, f);
  EXPECT_FALSE(fs::exists(path + ".part.png"));
  const GtFields g = load_gt(path);
  ASSERT_EQ(g.df.width(), w);
  ASSERT_EQ(g.df.height(), h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      EXPECT_NEAR(g.df(x, y), f.df(x, y), 16.0 / 65535 / 2 + 1e-6);
      const double da = std::abs(double(g.af(x, y)) - f.af(x, y));
      EXPECT_LT(std::min(da, std::numbers::pi - da), std::numbers::pi / 65536 / 2 + 1e-6);
      EXPECT_GE(g.af(x, y), 0.0f);
      EXPECT_LT(g.af(x, y), float(std::numbers::pi));
      EXPECT_EQ(g.count(x, y), f.count(x, y));
      EXPECT_EQ(g.hits(x, y), f.hits(x, y));
    }
  EXPECT_EQ(g.df(0, 0), 0.0f);
  EXPECT_FLOAT_EQ(g.df(1, 0), 16.0f);
  EXPECT_EQ(gt_relative_path("a/b/img.jpg"), "a/b/img.gt.png");
  fs::remove_all(dir);
}

TEST(GtIo, Errors) {
  const fs::path dir = temp_dir();
  EXPECT_THROW(load_gt((dir / "missing.gt.png").string()), dlsd::Error);
  { std::ofstream((dir / "junk.gt.png").string()) << "not a png"; }
  EXPECT_THROW(load_gt((dir / "junk.gt.png").string()), dlsd::Error);
  GtFields f{dlsd::Image<float>(4, 4), dlsd::Image<float>(4, 3), dlsd::Image<std::uint8_t>(4, 4),
             dlsd::Image<std::uint8_t>(4, 4), 16.0f};
  EXPECT_THROW(save_gt((dir / "bad.gt.png").string(), f), dlsd::Error);
  fs::remove_all(dir);
}

}  // namespace
