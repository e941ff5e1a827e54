// Protocols, detectors and reports: determinism under --seed, HPatches layout and resizing,
// segment files as a detector, and an end-to-end run on a synthetic scene.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dlsd/error.hpp"
#include "dlsd/eval/report.hpp"
#include "dlsd/eval/runner.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/io/lines_io.hpp"

namespace {

using namespace dlsd;
using namespace dlsd::eval;
namespace fs = std::filesystem;

fs::path temp_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("dlsd_eval_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Boxes of different grey levels on a noisy background: plenty of straight edges.
Image<std::uint8_t> scene(int w, int h) {
  Image<std::uint8_t> img(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) img(x, y) = std::uint8_t(60 + (x * 13 + y * 7) % 9);
  for (int r = 0; r < 12; ++r) {
    const int x0 = 20 + (r % 4) * (w / 4), y0 = 20 + (r / 4) * (h / 3), bw = w / 6 + 3 * r,
              bh = h / 5 + 2 * r;
    for (int y = y0; y < std::min(h, y0 + bh); ++y)
      for (int x = x0; x < std::min(w, x0 + bw); ++x) img(x, y) = std::uint8_t(120 + 10 * r);
  }
  return img;
}

std::string write_scene(const fs::path& dir, const std::string& name) {
  const Image<std::uint8_t> img = scene(320, 240);
  const std::string p = (dir / name).string();
  io::save_image(p, img.data(), img.width(), img.height(), 1);
  return p;
}

TEST(EvalProtocols, SyntheticPairsAreSeeded) {
  const fs::path d = temp_dir("syn");
  const std::string img = write_scene(d, "a.png");
  const auto p0 = synthetic_pairs({img}, {Photometric::Clean, Photometric::DarkNoisy}, 7);
  ASSERT_EQ(p0.size(), 2u);
  EXPECT_EQ(p0[0].name, "a__clean");
  const EvalPair a = load_pair(p0[0]), b = load_pair(synthetic_pairs({img}, {Photometric::Clean}, 7)[0]);
  EXPECT_EQ((a.H - b.H).norm(), 0.0);
  EXPECT_EQ(a.img1.vec(), b.img1.vec());
  // Same homography for every variant of an image; another seed gives another one.
  EXPECT_EQ((load_pair(p0[1]).H - a.H).norm(), 0.0);
  EXPECT_GT((load_pair(synthetic_pairs({img}, {Photometric::Clean}, 8)[0]).H - a.H).norm(), 1e-3);
  // image1(H p) = image0(p) at an interior point.
  const Point2 q = warp_point(a.H, {160, 120});
  ASSERT_TRUE(q.x > 1 && q.y > 1 && q.x < 318 && q.y < 238);
  EXPECT_NEAR(double(a.img1(int(std::lround(q.x)), int(std::lround(q.y)))), double(a.img0(160, 120)), 40.0);
  fs::remove_all(d);
}

TEST(EvalProtocols, PhotometricVariants) {
  const Image<std::uint8_t> img = scene(160, 120);
  EXPECT_EQ(apply_photometric(img, Photometric::Clean, 1).vec(), img.vec());
  const auto il = apply_photometric(img, Photometric::Illumination, 1);
  EXPECT_EQ(il.vec(), apply_photometric(img, Photometric::Illumination, 1).vec());
  EXPECT_NE(il.vec(), img.vec());
  const auto dn = apply_photometric(img, Photometric::DarkNoisy, 1);
  double m0 = 0, m1 = 0;
  for (std::size_t i = 0; i < img.size(); ++i) m0 += img.data()[i], m1 += dn.data()[i];
  EXPECT_LT(m1, 0.7 * m0);  // half the level after the digital gain
  EXPECT_EQ(parse_photometric("dark-noisy"), Photometric::DarkNoisy);
  EXPECT_THROW(parse_photometric("night"), Error);
}

// Binary PGM (OpenCV reads by content, so the .ppm name of HPatches is fine).
void write_pnm(const fs::path& p, const Image<std::uint8_t>& img) {
  std::ofstream f(p, std::ios::binary);
  f << "P5\n" << img.width() << ' ' << img.height() << "\n255\n";
  f.write(reinterpret_cast<const char*>(img.data()), std::streamsize(img.size()));
}

TEST(EvalProtocols, HpatchesLayoutAndResize) {
  const fs::path d = temp_dir("hp");
  fs::create_directories(d / "v_test");
  write_pnm(d / "v_test" / "1.ppm", scene(320, 240));
  // Image 2 = image 1 at half size: H maps image 1 to image 2.
  const Image<std::uint8_t> half(160, 120, 100);
  write_pnm(d / "v_test" / "2.ppm", half);
  std::ofstream(d / "v_test" / "H_1_2") << "0.5 0 0\n0 0.5 0\n0 0 1\n";
  ASSERT_TRUE(is_hpatches_layout(d.string()));
  const auto pairs = hpatches_pairs(d.string(), 200);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_EQ(pairs[0].name, "v_test__2");
  EXPECT_EQ(pairs[0].min_length, 20);
  const EvalPair p = load_pair(pairs[0]);
  // Image 0 capped to 200x150; image 1 resized to the same size; H adapted: S1 H S0^-1 = identity.
  EXPECT_EQ(p.img0.width(), 200);
  EXPECT_EQ(p.img1.height(), 150);
  EXPECT_LT((p.H - Mat3::Identity()).norm(), 1e-12);
  EXPECT_FALSE(is_hpatches_layout((d / "v_test").string()));
  fs::remove_all(d);
}

TEST(EvalProtocols, EndToEndWithFilesDetectorAndReports) {
  const fs::path d = temp_dir("e2e");
  const std::string img = write_scene(d, "s.png");
  const auto pairs = synthetic_pairs({img}, {Photometric::Clean}, 3);
  // Precompute OpenCV LSD lines as files, then score them through the files detector: the
  // numbers must be those of the built-in detector.
  const NamedDetector cv = opencv_lsd();
  const EvalPair p = load_pair(pairs[0]);
  fs::create_directories(d / "lines");
  for (int k = 0; k < 2; ++k) {
    io::LinesFile f;
    f.lines = cv.detect((k ? p.img1 : p.img0).view(), "");
    io::write_lines((d / "lines" / (p.name + "_" + std::to_string(k) + ".json")).string(), f);
  }
  int ticks = 0;
  const ProtocolRun r = run_pairs("synthetic", pairs, {cv, lines_from_files("files", (d / "lines").string())},
                                  {}, [&] { ++ticks; });
  EXPECT_EQ(ticks, 1);
  ASSERT_EQ(r.runs.size(), 2u);
  const DetectorRun &a = r.runs[0], &b = r.runs[1];
  EXPECT_GT(a.agg.num_lines, 10);
  EXPECT_GT(a.agg.orth_rep[2], 0.3);
  for (std::size_t t = 0; t < 5; ++t) EXPECT_NEAR(a.agg.orth_rep[t], b.agg.orth_rep[t], 1e-6);
  EXPECT_EQ(a.h_score, b.h_score);
  EXPECT_EQ(a.h_score_image1, b.h_score_image1);
  EXPECT_EQ(a.h_score, 1.0);  // a clean synthetic pair with plenty of lines
  const std::string md = markdown_table(r);
  EXPECT_NE(md.find("| metric | opencv-lsd | files |"), std::string::npos) << md;
  EXPECT_NE(md.find("Orth-LE@50"), std::string::npos);
  const nlohmann::json j = to_json(r);
  EXPECT_EQ(j["detectors"]["files"]["pairs"].size(), 1u);
  plot_repeatability(r, (d / "rep.png").string());
  EXPECT_GT(fs::file_size(d / "rep.png"), 1000u);
  EXPECT_THROW(lines_from_files("x", (d / "none").string()), Error);
  EXPECT_THROW(lines_from_files("files", (d / "lines").string()).detect(p.img0.view(), "missing"), Error);
  EXPECT_THROW(DetectorRegistry().make("hawp"), Error);
  fs::remove_all(d);
}

}  // namespace

namespace {

TEST(EvalProtocols, RegisteringADetectorIsOneLine) {
  dlsd::eval::DetectorRegistry reg;
  EXPECT_TRUE(reg.has("opencv-lsd"));
  reg.add("const", "one fixed segment", [] {
    return dlsd::eval::NamedDetector{"const", [](dlsd::ImageView<const std::uint8_t>, const std::string&) {
                                       return dlsd::Segments{{0, 0, 10, 0}};
                                     }};
  });
  ASSERT_TRUE(reg.has("const"));
  EXPECT_EQ(reg.make("const").detect({}, "k").size(), 1u);
  EXPECT_NE(reg.help().find("one fixed segment"), std::string::npos);
}

}  // namespace
