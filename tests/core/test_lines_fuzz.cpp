// Mutation fuzzing of the segment-file readers (issue 11): every mutated file must either parse
// or raise dlsd::Error; anything else (a crash, another exception type) fails the test.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/io/lines_io.hpp"

namespace fs = std::filesystem;

TEST(LinesFuzz, MutatedFilesParseOrFailCleanly) {
  const auto d = fs::temp_directory_path() / ("dlsd_lines_fuzz_" + std::to_string(::getpid()));
  fs::create_directories(d);
  dlsd::io::LinesFile f;
  f.width = 64;
  f.height = 48;
  f.lines = {{1, 2, 3, 4}, {10.5, 20.25, 30, 40}, {0, 0, 63, 47}};
  f.scores = {1, 2, 3};
  std::mt19937_64 rng(7);
  int parsed = 0, rejected = 0;
  for (const std::string ext : {".json", ".csv", ".txt", ".npy"}) {
    const auto good = (d / ("good" + ext)).string();
    dlsd::io::write_lines(good, f);
    std::ifstream in(good, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    for (int i = 0; i < 400; ++i) {
      std::string m = bytes;
      const int edits = 1 + int(rng() % 4);
      for (int e = 0; e < edits && !m.empty(); ++e) {
        const std::size_t pos = rng() % m.size();
        switch (rng() % 4) {
          case 0: m[pos] = char(rng()); break;                     // overwrite
          case 1: m.resize(pos); break;                            // truncate
          case 2: m.insert(pos, 1, "0123456789-.,[]{}e \n\"nan"[rng() % 25]); break;
          default: m.erase(pos, 1 + rng() % 8); break;
        }
      }
      const auto path = (d / ("m" + ext)).string();
      std::ofstream(path, std::ios::binary) << m;
      try {
        const auto r = dlsd::io::read_lines(path);
        for (const auto& s : r.lines) ASSERT_TRUE(std::isfinite(s.x1) && std::isfinite(s.y2));
        ++parsed;
      } catch (const dlsd::Error&) {
        ++rejected;
      }
    }
  }
  std::printf("lines fuzz: %d parsed, %d rejected with dlsd::Error\n", parsed, rejected);
  EXPECT_GT(rejected, 0);
  fs::remove_all(d);
}
