// Soak (issue 11): many detections in one process keep memory flat and give identical output,
// whatever the thread count: the bundled model's network, LSD, the fits and the refinement, every
// coordinate and score compared (issue 22: the network used to be replaced by rasterized fields
// and only x1 and y2 compared). The count comes from DLSD_SOAK_N (default 1000 in the slow test).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "dlsd/detector/detector.hpp"
#include "support/test_paths.hpp"

namespace fs = std::filesystem;

namespace {

long rss_kb() {
  std::ifstream f("/proc/self/status");
  std::string k;
  long v = 0;
  while (f >> k) {
    if (k == "VmRSS:") {
      f >> v;
      return v;
    }
    std::getline(f, k);
  }
  return 0;
}

std::string model_file() {
  const fs::path p = fs::path(dlsd::test::source_dir()) / "models" / "deeplsd.dlsd";
  return fs::exists(p) ? p.string() : "";
}

dlsd::Image<std::uint8_t> scene(int w, int h) {
  dlsd::Image<std::uint8_t> img(w, h, 50);
  for (int y = h / 4; y < 3 * h / 4; ++y)
    for (int x = w / 5; x < 4 * w / 5; ++x) img(x, y) = 190;
  return img;
}

void expect_same(const dlsd::DetectResult& r, const dlsd::DetectResult& ref, int run) {
  ASSERT_EQ(r.lines.size(), ref.lines.size()) << "run " << run;
  ASSERT_EQ(r.scores.size(), ref.scores.size()) << "run " << run;
  for (std::size_t k = 0; k < r.lines.size(); ++k) {
    ASSERT_EQ(r.lines[k].x1, ref.lines[k].x1) << "run " << run << ", line " << k;
    ASSERT_EQ(r.lines[k].y1, ref.lines[k].y1) << "run " << run << ", line " << k;
    ASSERT_EQ(r.lines[k].x2, ref.lines[k].x2) << "run " << run << ", line " << k;
    ASSERT_EQ(r.lines[k].y2, ref.lines[k].y2) << "run " << run << ", line " << k;
    ASSERT_EQ(r.scores[k], ref.scores[k]) << "run " << run << ", line " << k;
  }
  ASSERT_EQ(r.vp_index, ref.vp_index) << "run " << run;
  ASSERT_EQ(r.vps, ref.vps) << "run " << run;
}

}  // namespace

TEST(Soak, FlatMemoryAndIdenticalOutput) {
  const char* env = std::getenv("DLSD_SOAK_N");
  const int n = env ? std::atoi(env) : 50;
  const int w = 96, h = 72;
  const auto img = scene(w, h);
  const std::string model = model_file();
  if (model.empty()) GTEST_SKIP() << "models/deeplsd.dlsd is absent";
  dlsd::DetectorOptions o;
  o.weights = model;
  o.device = "cpu";
  o.threads = 2;
  o.refine = true;
  dlsd::Detector d2(o);
  o.threads = 1;
  dlsd::Detector d1(o);
  const auto ref = d1.detect(img.view());
  // The rectangle's four sides (x 19..76, y 18..53), each found.
  ASSERT_GE(ref.lines.size(), 4u);
  ASSERT_EQ(ref.scores.size(), ref.lines.size());
  for (const dlsd::Segment& side : dlsd::Segments{{18.5, 17.5, 76.5, 17.5},
                                                  {76.5, 17.5, 76.5, 53.5},
                                                  {76.5, 53.5, 18.5, 53.5},
                                                  {18.5, 53.5, 18.5, 17.5}}) {
    const bool found = std::any_of(ref.lines.begin(), ref.lines.end(), [&](const dlsd::Segment& s) {
      auto near = [&](double x, double y) {
        const double dx = side.x2 - side.x1, dy = side.y2 - side.y1;
        return std::fabs(dy * (x - side.x1) - dx * (y - side.y1)) / std::hypot(dx, dy) < 1.5;
      };
      return near(s.x1, s.y1) && near(s.x2, s.y2) && s.length() > 20;
    });
    EXPECT_TRUE(found) << "side " << side.x1 << "," << side.y1 << " -> " << side.x2 << "," << side.y2;
  }
  long rss_after_warmup = 0, rss_peak = 0;
  for (int i = 0; i < n; ++i) {
    expect_same(d2.detect(img.view()), ref, i);
    if (::testing::Test::HasFatalFailure()) return;
    if (i == std::min(10, n - 1)) rss_after_warmup = rss_kb();
    rss_peak = std::max(rss_peak, rss_kb());
  }
  std::printf("soak: %d detections, RSS after warm-up %ld kB, peak %ld kB\n", n, rss_after_warmup, rss_peak);
#ifndef __SANITIZE_ADDRESS__
  EXPECT_LT(rss_peak - rss_after_warmup, 16 * 1024) << "memory grew by more than 16 MB";
#else
  // AddressSanitizer keeps freed blocks in its quarantine (256 MB by default), so the resident
  // size grows by design; LeakSanitizer checks for leaks at exit instead.
  std::printf("soak: RSS bound not checked under AddressSanitizer (quarantine)\n");
#endif
}
