// Round trips of every segment format and clear errors on malformed files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "dlsd/error.hpp"
#include "dlsd/io/lines_io.hpp"

namespace fs = std::filesystem;
using dlsd::io::LinesFile;

namespace {

fs::path tmpdir() {
  auto d = fs::temp_directory_path() / ("dlsd_lines_io_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

LinesFile sample() {
  LinesFile f;
  f.width = 640;
  f.height = 480;
  f.lines = {{0.5, 1.25, 100.75, 200.0}, {-3.0, 7.5, 12.125, 479.5}, {320, 240, 321, 241}};
  f.scores = {0.9, 0.5, 0.125};
  return f;
}

void write_text(const fs::path& p, const std::string& s) {
  std::ofstream(p) << s;
}

}  // namespace

class LinesRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(LinesRoundTrip, PreservesCoordinates) {
  const auto path = (tmpdir() / ("a" + GetParam())).string();
  const auto in = sample();
  dlsd::io::write_lines(path, in);
  const auto out = dlsd::io::read_lines(path);
  ASSERT_EQ(out.lines.size(), in.lines.size());
  // .npy stores float32: the sample values are exact in float32.
  for (std::size_t i = 0; i < in.lines.size(); ++i) {
    EXPECT_DOUBLE_EQ(out.lines[i].x1, in.lines[i].x1) << GetParam() << " line " << i;
    EXPECT_DOUBLE_EQ(out.lines[i].y1, in.lines[i].y1);
    EXPECT_DOUBLE_EQ(out.lines[i].x2, in.lines[i].x2);
    EXPECT_DOUBLE_EQ(out.lines[i].y2, in.lines[i].y2);
  }
  {  // every format carries the scores
    ASSERT_EQ(out.scores.size(), in.scores.size()) << GetParam();
    // .npy stores float32
    for (std::size_t i = 0; i < in.scores.size(); ++i) EXPECT_FLOAT_EQ(float(out.scores[i]), float(in.scores[i]));
  }
  if (GetParam() == ".json") {
    EXPECT_EQ(out.width, 640);
    EXPECT_EQ(out.height, 480);
  }
}

INSTANTIATE_TEST_SUITE_P(Formats, LinesRoundTrip, ::testing::Values(".json", ".csv", ".txt", ".npy"));

TEST(LinesIo, NpyMatchesNumpyLayout) {
  // Header layout per the NumPy format spec: 10-byte preamble + header padded to 64 bytes.
  // With scores N x 5 (x1, y1, x2, y2, score: LIMAP's detectors), plain N x 2 x 2.
  for (const bool plain : {false, true}) {
    const auto path = (tmpdir() / "layout.npy").string();
    dlsd::io::write_lines(path, sample(), dlsd::io::WriteOptions{plain});
    EXPECT_EQ(fs::file_size(path), 128u + 3 * (plain ? 16 : 20));
    std::ifstream f(path, std::ios::binary);
    std::string head(128, '\0');
    f.read(head.data(), 128);
    EXPECT_NE(head.find(plain ? "'shape': (3, 2, 2)" : "'shape': (3, 5)"), std::string::npos) << head;
    EXPECT_EQ(head[127], '\n');
    EXPECT_EQ(dlsd::io::read_lines(path).scores.size(), plain ? 0u : 3u);
  }
}

TEST(LinesIo, JsonExtraArraysSurvive) {
  auto in = sample();
  in.extra["widths"] = {1.5, 2.0, 3.0};
  const auto path = (tmpdir() / "extra.json").string();
  dlsd::io::write_lines(path, in);
  const auto out = dlsd::io::read_lines(path);
  ASSERT_EQ(out.extra.count("widths"), 1u);
  EXPECT_DOUBLE_EQ(out.extra.at("widths")[1], 2.0);
}

TEST(LinesIo, ErrorsNameTheProblem) {
  const auto d = tmpdir();
  auto expect_input_error = [](const std::string& p, const std::string& needle) {
    try {
      dlsd::io::read_lines(p);
      ADD_FAILURE() << "no error for " << p;
    } catch (const dlsd::Error& e) {
      EXPECT_EQ(e.kind(), dlsd::ErrorKind::Input) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  expect_input_error((d / "missing.json").string(), "no such file");
  write_text(d / "bad.json", "{\"lines\": [[1, 2, 3]]}");
  expect_input_error((d / "bad.json").string(), "[x1, y1, x2, y2]");
  write_text(d / "trunc.txt", "3\n1 2 3 4\n");
  expect_input_error((d / "trunc.txt").string(), "expected 3 lines, found 1");
  write_text(d / "nan.csv", "x1,y1,x2,y2\n1,2,nan,4\n");
  expect_input_error((d / "nan.csv").string(), "non-finite");
  write_text(d / "junk.npy", "hello");
  expect_input_error((d / "junk.npy").string(), "not a .npy");
  write_text(d / "count.json", "{\"lines\": [[1, 2, 3, 4]], \"scores\": [1, 2]}");
  expect_input_error((d / "count.json").string(), "\"scores\" has 2 values for 1 lines");
}

TEST(LinesIo, UnknownExtensionIsUsageError) {
  try {
    dlsd::io::write_lines((tmpdir() / "x.xml").string(), sample());
    FAIL();
  } catch (const dlsd::Error& e) {
    EXPECT_EQ(e.kind(), dlsd::ErrorKind::Usage);
  }
}
