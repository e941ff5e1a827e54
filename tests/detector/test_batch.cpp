// Detector::detect_batch (issue 24): the pipelined batch (image k's network on the device while
// image k-1's CPU stages run and image k+1 is loaded and uploaded) gives the results of the
// one-by-one batch and of detect() byte for byte, reports a bad image to its own done() call
// while the others complete, and its timelines show the overlap.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "dlsd/detector/detector.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"
#include "support/test_paths.hpp"

namespace fs = std::filesystem;

namespace {

std::string bundled_model() {
  const fs::path p = fs::path(dlsd::test::source_dir()) / "models" / "deeplsd.dlsd";
  return fs::exists(p) ? p.string() : "";
}

// Rectangles of several grey levels on a darker background: straight edges for the model.
dlsd::Image<std::uint8_t> scene(int w, int h, int seed) {
  dlsd::Image<std::uint8_t> img(w, h, std::uint8_t(40 + seed * 7));
  for (int k = 0; k < 3; ++k) {
    const int x0 = (w * (k + 1 + seed)) / 9 % (w / 2), y0 = (h * (2 * k + seed)) / 11 % (h / 2);
    const int x1 = std::min(w - 2, x0 + w / 3 + 5 * k), y1 = std::min(h - 2, y0 + h / 3 + 3 * seed);
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) img(x, y) = std::uint8_t(120 + 40 * k);
  }
  return img;
}

bool same(const dlsd::DetectResult& a, const dlsd::DetectResult& b) {
  auto eq = [](const dlsd::Image<float>& x, const dlsd::Image<float>& y) {
    return x.width() == y.width() && x.height() == y.height() &&
           std::memcmp(x.data(), y.data(), x.size() * sizeof(float)) == 0;
  };
  bool lines = a.lines.size() == b.lines.size() && a.scores == b.scores;
  for (std::size_t i = 0; lines && i < a.lines.size(); ++i)
    lines = std::memcmp(&a.lines[i], &b.lines[i], sizeof(dlsd::Segment)) == 0;
  return lines && eq(a.fields.df, b.fields.df) && eq(a.fields.af, b.fields.af);
}

struct Outcome {
  std::optional<dlsd::DetectResult> result;
  std::string error;
  dlsd::ErrorKind kind = dlsd::ErrorKind::Internal;
};

std::vector<Outcome> run(dlsd::Detector& det, const dlsd::BatchLoad& load, std::size_t n, bool pipeline) {
  std::vector<Outcome> out(n);
  std::size_t expected = 0;
  det.detect_batch(
      n, load,
      [&](std::size_t i, dlsd::ImageView<const std::uint8_t>, dlsd::DetectResult* r, std::exception_ptr e) {
        EXPECT_EQ(i, expected++) << "done() in order";
        if (r) out[i].result = *r;
        try {
          if (e) std::rethrow_exception(e);
        } catch (const dlsd::Error& err) {
          out[i].error = err.what();
          out[i].kind = err.kind();
        }
      },
      pipeline);
  EXPECT_EQ(expected, n);
  return out;
}

// A detector on `device`, or nullopt when the machine has no such device (no Vulkan driver).
std::optional<dlsd::Detector> detector(const std::string& device) {
  dlsd::DetectorOptions o;
  o.weights = bundled_model();
  o.device = device;
  try {
    return std::optional<dlsd::Detector>(std::in_place, o);
  } catch (const dlsd::Error& e) {
    if (e.kind() == dlsd::ErrorKind::Device) return std::nullopt;
    throw;
  }
}

class DetectBatch : public ::testing::TestWithParam<std::string> {};

// Several images of different sizes (one repeated, one reduced by max_side): pipelined, one by
// one and detect() agree byte for byte on fields, lines and scores.
TEST_P(DetectBatch, PipelinedEqualsOneByOne) {
  if (bundled_model().empty()) GTEST_SKIP() << "no bundled model";
  auto det = detector(GetParam());
  if (!det) GTEST_SKIP() << "no " << GetParam() << " device";
  const std::vector<std::pair<int, int>> sizes{{120, 90}, {97, 61}, {120, 90}, {64, 128}, {150, 100}};
  std::vector<dlsd::Image<std::uint8_t>> imgs;
  for (std::size_t i = 0; i < sizes.size(); ++i)
    imgs.push_back(scene(sizes[i].first, sizes[i].second, int(i)));
  auto load = [&](std::size_t i) { return imgs[i]; };
  const auto seq = run(*det, load, imgs.size(), false), pipe = run(*det, load, imgs.size(), true);
  std::size_t lines = 0;
  for (std::size_t i = 0; i < imgs.size(); ++i) {
    ASSERT_TRUE(seq[i].result && pipe[i].result) << seq[i].error << pipe[i].error;
    const dlsd::DetectResult one = det->detect(imgs[i].view());
    EXPECT_TRUE(same(*pipe[i].result, *seq[i].result)) << "image " << i;
    EXPECT_TRUE(same(one, *seq[i].result)) << "image " << i;
    lines += one.lines.size();
  }
  EXPECT_GT(lines, 10u) << "the scenes have edges to find";
}

// A corrupt file and an image below the network's minimum are reported for their own index,
// with the file named, and every other image completes with its one-by-one result; an exception
// from done() ends the batch and leaves the detector usable.
TEST_P(DetectBatch, ABadImageIsReportedAndTheOthersComplete) {
  if (bundled_model().empty()) GTEST_SKIP() << "no bundled model";
  auto det = detector(GetParam());
  if (!det) GTEST_SKIP() << "no " << GetParam() << " device";
  const fs::path dir = fs::temp_directory_path() / ("dlsd_batch_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string corrupt = (dir / "corrupt.png").string();
  std::ofstream(corrupt) << "not an image";
  const std::vector<dlsd::Image<std::uint8_t>> imgs{scene(100, 80, 1), scene(90, 70, 2), scene(7, 7, 0),
                                                    scene(110, 60, 3), scene(100, 80, 4)};
  auto load = [&](std::size_t i) { return i == 1 ? dlsd::io::load_gray(corrupt) : imgs[i]; };
  for (bool pipeline : {false, true}) {
    const auto got = run(*det, load, imgs.size(), pipeline);
    EXPECT_FALSE(got[1].result);
    EXPECT_EQ(got[1].kind, dlsd::ErrorKind::Input);
    EXPECT_NE(got[1].error.find("corrupt.png"), std::string::npos) << got[1].error;
    EXPECT_FALSE(got[2].result);
    EXPECT_EQ(got[2].kind, dlsd::ErrorKind::Input);
    EXPECT_NE(got[2].error.find("8x8 minimum"), std::string::npos) << got[2].error;
    for (std::size_t i : {0u, 3u, 4u}) {
      ASSERT_TRUE(got[i].result) << "image " << i << ": " << got[i].error;
      EXPECT_TRUE(same(*got[i].result, det->detect(imgs[i].view()))) << "image " << i;
    }
    // done() throws at image 0: the batch stops (images 1 and 2 may be in flight) and the next
    // detection still gets its own fields.
    std::size_t calls = 0;
    EXPECT_THROW(
        det->detect_batch(
            imgs.size(), [&](std::size_t i) { return imgs[i == 2 ? 0 : i]; },
            [&](std::size_t, dlsd::ImageView<const std::uint8_t>, dlsd::DetectResult*, std::exception_ptr) {
              ++calls;
              throw std::runtime_error("stop");
            },
            pipeline),
        std::runtime_error);
    EXPECT_EQ(calls, 1u);
    EXPECT_TRUE(same(det->detect(imgs[3].view()), *got[3].result));
  }
  fs::remove_all(dir);
}

// The timelines: in the pipelined batch some image's network (its device work, or the CPU
// engine's forward) runs while an earlier image's CPU stages do; one by one, never.
TEST_P(DetectBatch, PipelinedTimelinesOverlapTheNetworkWithTheCpuStages) {
  if (bundled_model().empty()) GTEST_SKIP() << "no bundled model";
  auto det = detector(GetParam());
  if (!det) GTEST_SKIP() << "no " << GetParam() << " device";
  std::vector<dlsd::Image<std::uint8_t>> imgs;
  for (int i = 0; i < 4; ++i) imgs.push_back(scene(160, 120, i));
  auto load = [&](std::size_t i) { return imgs[i]; };
  for (bool pipeline : {false, true}) {
    const auto got = run(*det, load, imgs.size(), pipeline);
    std::vector<std::map<std::string, dlsd::TimeSpan>> tl;
    for (const auto& o : got) {
      ASSERT_TRUE(o.result);
      tl.emplace_back();
      for (const auto& s : o.result->timeline) {
        EXPECT_LE(s.begin_ns, s.end_ns) << s.name;
        tl.back()[s.name] = s;
      }
      for (const char* n : {"load", "resize", "cpu-stages"}) EXPECT_TRUE(tl.back().count(n)) << n;
    }
    const char* net = tl[0].count("gpu:unet") ? "gpu:unet" : "unet";
    double overlap_ms = 0;
    for (std::size_t k = 0; k < tl.size(); ++k)
      for (std::size_t j = 0; j < k; ++j) {
        const auto &a = tl[k].at(net), &c = tl[j].at("cpu-stages");
        overlap_ms +=
            double(std::max<int64_t>(0, std::min(a.end_ns, c.end_ns) - std::max(a.begin_ns, c.begin_ns))) *
            1e-6;
      }
    if (pipeline)
      EXPECT_GT(overlap_ms, 0.0) << "no image's network overlapped an earlier image's CPU stages";
    else
      EXPECT_EQ(overlap_ms, 0.0) << "one by one, nothing overlaps";
  }
}

INSTANTIATE_TEST_SUITE_P(Devices, DetectBatch, ::testing::Values("cpu", "vulkan"),
                         [](const auto& p) { return p.param; });

}  // namespace
