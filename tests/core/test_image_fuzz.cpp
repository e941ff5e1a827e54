// Mutation fuzzing of the image readers that take outside bytes (issue 11): OpenCV's decoders
// behind io::load_gray (PNG, JPEG, BMP, PGM, TIFF) and our PFM reader. Every mutated file must
// either decode to a non-empty image or raise dlsd::Error; a crash, a hang or another exception
// type fails the test (run under the asan preset too).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/io/pfm.hpp"

namespace fs = std::filesystem;

namespace {

std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {(std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()};
}

// 1-4 random edits: overwrite a byte, truncate, insert a byte, erase a run.
std::string mutate(std::string m, std::mt19937_64& rng) {
  const int edits = 1 + int(rng() % 4);
  for (int e = 0; e < edits && !m.empty(); ++e) {
    const std::size_t pos = rng() % m.size();
    switch (rng() % 4) {
      case 0:
        m[pos] = char(rng());
        break;
      case 1:
        m.resize(pos);
        break;
      case 2:
        m.insert(pos, 1, char(rng()));
        break;
      default:
        m.erase(pos, 1 + rng() % 8);
        break;
    }
  }
  return m;
}

struct Tally {
  int decoded = 0, rejected = 0;
};

}  // namespace

TEST(ImageFuzz, MutatedImagesDecodeOrFailCleanly) {
  const auto d = fs::temp_directory_path() / ("dlsd_image_fuzz_" + std::to_string(::getpid()));
  fs::create_directories(d);
  const int w = 40, h = 30;
  std::vector<std::uint8_t> px(std::size_t(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) px[std::size_t(y) * w + x] = std::uint8_t((x * 7 + y * 13) % 256);
  std::mt19937_64 rng(11);
  for (const std::string ext : {".png", ".jpg", ".pgm"}) {
    const auto good = (d / ("good" + ext)).string();
    dlsd::io::save_image(good, px.data(), w, h, 1);
    const std::string bytes = read_bytes(good);
    ASSERT_FALSE(bytes.empty()) << ext;
    Tally t;
    for (int i = 0; i < 150; ++i) {
      const auto path = (d / ("m" + ext)).string();
      std::ofstream(path, std::ios::binary) << mutate(bytes, rng);
      try {
        const auto img = dlsd::io::load_gray(path);
        ASSERT_FALSE(img.empty()) << ext << " mutation " << i;
        ASSERT_GT(img.width(), 0);
        ++t.decoded;
      } catch (const dlsd::Error& e) {
        EXPECT_EQ(e.kind(), dlsd::ErrorKind::Input) << e.what();
        ++t.rejected;
      }
    }
    std::printf("image fuzz %s: %d decoded, %d rejected with dlsd::Error\n", ext.c_str(), t.decoded,
                t.rejected);
    EXPECT_GT(t.rejected, 0) << ext;
  }
  fs::remove_all(d);
}

TEST(ImageFuzz, MutatedPfmReadOrFailCleanly) {
  const auto d = fs::temp_directory_path() / ("dlsd_pfm_fuzz_" + std::to_string(::getpid()));
  fs::create_directories(d);
  dlsd::Image<float> f(17, 9);
  for (int y = 0; y < f.height(); ++y)
    for (int x = 0; x < f.width(); ++x) f(x, y) = 0.25f * float(x) - float(y);
  const auto good = (d / "good.pfm").string();
  dlsd::io::write_pfm(good, f.view());
  const std::string bytes = read_bytes(good);
  std::mt19937_64 rng(5);
  Tally t;
  for (int i = 0; i < 600; ++i) {
    const auto path = (d / "m.pfm").string();
    std::ofstream(path, std::ios::binary) << mutate(bytes, rng);
    try {
      const auto img = dlsd::io::read_pfm(path);
      ASSERT_FALSE(img.empty()) << "mutation " << i;
      ++t.decoded;
    } catch (const dlsd::Error&) {
      ++t.rejected;
    }
  }
  std::printf("pfm fuzz: %d read, %d rejected with dlsd::Error\n", t.decoded, t.rejected);
  EXPECT_GT(t.rejected, 0);
  fs::remove_all(d);
}
