// `deeplsd gt` end to end: runs the built executable (skipped when it has not been built) on
// synthetic images in sub-folders: mirrored output layout, readable GT, resumability (finished
// images are skipped, a deleted one is recomputed bit-identically), exit codes.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "dlsd/gt/gt_io.hpp"
#include "dlsd/io/image_io.hpp"

namespace fs = std::filesystem;

namespace {

std::string exe() {
  const char* dir = std::getenv("DLSD_TEST_BINARY_DIR");
  return dir ? std::string(dir) + "/deeplsd" : std::string();
}

int run(const std::string& args) {
  const int rc = std::system((exe() + " " + args + " > /dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

std::string bytes(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
}

void write_scene(const fs::path& p, int shift) {
  dlsd::Image<std::uint8_t> img(96, 72, 50);
  for (int y = 0; y < 72; ++y)
    for (int x = 0; x < 96; ++x)
      if (x > 20 + shift && x < 70 && y > 15 && y < 55 + shift / 2) img(x, y) = 200;
  fs::create_directories(p.parent_path());
  dlsd::io::save_image(p.string(), img.data(), 96, 72, 1);
}

}  // namespace

TEST(GtCli, MirroredResumableDeterministic) {
  if (exe().empty() || !fs::exists(exe())) GTEST_SKIP() << "deeplsd executable not built";
  const fs::path dir = fs::temp_directory_path() / ("dlsd_test_cli_gt_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  write_scene(dir / "in/a/x.png", 0);
  write_scene(dir / "in/a/y.png", 5);
  write_scene(dir / "in/b/x.png", 9);  // same file name in another folder: no collision
  const std::string out = (dir / "out").string();
  const std::string base = "gt " + (dir / "in").string() + " -o " + out + " --num-warps 8";
  ASSERT_EQ(run(base + " --threads 2"), 0);
  for (const char* rel : {"a/x.gt.png", "a/y.gt.png", "b/x.gt.png"}) {
    ASSERT_TRUE(fs::exists(dir / "out" / rel)) << rel;
    const auto g = dlsd::gt::load_gt((dir / "out" / rel).string());
    EXPECT_EQ(g.df.width(), 96);
    // A box edge is a line: some pixels at DF ~ 0, and the identity warp sees every pixel.
    float mn = 99;
    for (float v : g.df.vec()) mn = std::min(mn, v);
    EXPECT_LT(mn, 0.6f) << rel;
    for (auto c : g.count.vec()) ASSERT_GE(c, 1);
  }
  EXPECT_FALSE(fs::exists(dir / "out/a/x.gt.png.part.png"));
  // Resume: finished files are left alone; a deleted one comes back identical; a stale
  // partial file does not count as finished.
  const std::string ay = bytes(dir / "out/a/y.gt.png");
  const auto t_ax = fs::last_write_time(dir / "out/a/x.gt.png");
  fs::remove(dir / "out/a/y.gt.png");
  { std::ofstream(dir / "out/a/y.gt.png.part.png") << "junk"; }
  ASSERT_EQ(run(base + " --threads 1"), 0);
  EXPECT_EQ(fs::last_write_time(dir / "out/a/x.gt.png"), t_ax);
  EXPECT_EQ(bytes(dir / "out/a/y.gt.png"), ay);
  // Single-file input, other folder: the same GT (seed from the file name).
  ASSERT_EQ(
      run("gt " + (dir / "in/a/y.png").string() + " -o " + (dir / "single").string() + " --num-warps 8"), 0);
  EXPECT_EQ(bytes(dir / "single/y.gt.png"), ay);
  // Exit codes.
  EXPECT_EQ(run(base + " --num-warps 0"), 1);
  EXPECT_EQ(run("gt " + (dir / "missing").string() + " -o " + out), 2);
  { std::ofstream(dir / "in/bad.png") << "not an image"; }
  EXPECT_EQ(run(base), 2);  // the bad one fails, the others are skipped as done
  fs::remove_all(dir);
}
