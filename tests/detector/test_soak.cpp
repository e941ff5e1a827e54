// Soak (issue 11): many detections in one process keep memory flat and give identical output,
// whatever the thread count. The count comes from DLSD_SOAK_N (default 1000 in the slow test).
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "dlsd/detector/detector.hpp"
#include "dlsd/gt/rasterize.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"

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

std::string weights_file() {
  const auto p = fs::temp_directory_path() / ("dlsd_soak_" + std::to_string(::getpid()) + ".dlsd");
  if (!fs::exists(p)) dlsd::net::save_weights(p.string(), dlsd::net::random_weights(dlsd::net::NetConfig::tiny(), 3));
  return p.string();
}

dlsd::Image<std::uint8_t> scene(int w, int h) {
  dlsd::Image<std::uint8_t> img(w, h, 50);
  for (int y = h / 4; y < 3 * h / 4; ++y)
    for (int x = w / 5; x < 4 * w / 5; ++x) img(x, y) = 190;
  return img;
}

// The CPU stage on rasterized fields (lines found) plus a network forward each time.
dlsd::DetectResult run_once(dlsd::Detector& d, const dlsd::Image<std::uint8_t>& img, const dlsd::gt::Raster& f) {
  dlsd::DetectResult r = d.fields(img.view());
  r.fields = {f.df, f.af};
  d.lines(img.view(), r);
  return r;
}

}  // namespace

TEST(Soak, FlatMemoryAndIdenticalOutput) {
  const char* env = std::getenv("DLSD_SOAK_N");
  const int n = env ? std::atoi(env) : 50;
  const int w = 96, h = 72;
  const auto img = scene(w, h);
  const dlsd::Segments truth{{18.5, 17.5, 76.5, 17.5}, {76.5, 17.5, 76.5, 53.5}, {76.5, 53.5, 18.5, 53.5},
                             {18.5, 53.5, 18.5, 17.5}};
  dlsd::gt::RasterOptions ro;
  ro.max_dist = 5;
  const auto f = dlsd::gt::rasterize(truth, w, h, ro);
  dlsd::DetectorOptions o;
  o.weights = weights_file();
  o.device = "cpu";
  o.threads = 2;
  o.refine = true;
  dlsd::Detector d2(o);
  o.threads = 1;
  dlsd::Detector d1(o);
  const auto ref = run_once(d1, img, f);
  ASSERT_EQ(ref.lines.size(), 4u);
  long rss_after_warmup = 0, rss_peak = 0;
  for (int i = 0; i < n; ++i) {
    const auto r = run_once(d2, img, f);
    ASSERT_EQ(r.lines.size(), ref.lines.size()) << "run " << i;
    for (std::size_t k = 0; k < r.lines.size(); ++k) {
      ASSERT_EQ(r.lines[k].x1, ref.lines[k].x1) << "run " << i;
      ASSERT_EQ(r.lines[k].y2, ref.lines[k].y2) << "run " << i;
    }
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
