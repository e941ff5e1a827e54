// PFM: standard single-channel float images (rows stored bottom to top, negative scale =
// little-endian), as written by numpy/OpenCV tools.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "dlsd/error.hpp"
#include "dlsd/io/pfm.hpp"

namespace fs = std::filesystem;

namespace {
fs::path tmpdir() {
  auto d = fs::temp_directory_path() / ("dlsd_pfm_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}
}  // namespace

TEST(Pfm, RoundTripAndRowOrder) {
  dlsd::Image<float> img(3, 2);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) img(x, y) = float(10 * y + x) + 0.25f;
  const auto path = (tmpdir() / "a.pfm").string();
  dlsd::io::write_pfm(path, img.view());
  // The file's first data row is the image's bottom row (PFM spec).
  std::ifstream f(path, std::ios::binary);
  std::string data((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const std::string header = "Pf\n3 2\n-1.0\n";
  ASSERT_EQ(data.substr(0, header.size()), header);
  float first;
  std::memcpy(&first, data.data() + header.size(), 4);
  EXPECT_FLOAT_EQ(first, 10.25f);
  const auto back = dlsd::io::read_pfm(path);
  ASSERT_EQ(back.width(), 3);
  ASSERT_EQ(back.height(), 2);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x) EXPECT_FLOAT_EQ(back(x, y), img(x, y));
}

TEST(Pfm, RejectsBadFiles) {
  const auto d = tmpdir();
  std::ofstream(d / "rgb.pfm") << "PF\n1 1\n-1.0\n000000000000";
  std::ofstream(d / "short.pfm") << "Pf\n4 4\n-1.0\n0000";
  EXPECT_THROW(dlsd::io::read_pfm((d / "rgb.pfm").string()), dlsd::Error);
  EXPECT_THROW(dlsd::io::read_pfm((d / "short.pfm").string()), dlsd::Error);
  EXPECT_THROW(dlsd::io::read_pfm((d / "none.pfm").string()), dlsd::Error);
}
