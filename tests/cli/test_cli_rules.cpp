// The input, output and vocabulary rules of the command line (issue 21, README "Reliability"),
// each checked through the `deeplsd` binary: damaged images, segment files of another image
// size, output paths, standard streams, 16-bit / float / RGBA pixels, quiet batches and the
// shared option names. Scenes are synthetic, with known lines.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "dlsd/io/codec.hpp"
#include "dlsd/io/pfm.hpp"
#include "dlsd/io/lines_io.hpp"
#include "dlsd/io/pfm.hpp"
#include "dlsd/net/weights_io.hpp"
#include "support/test_paths.hpp"

namespace fs = std::filesystem;

namespace {

std::string deeplsd() {
  const char* b = std::getenv("DLSD_TEST_BINARY_DIR");
  return std::string(b ? b : ".") + "/deeplsd";
}

bool have_model() {
  return fs::exists(dlsd::test::source_dir() + "/models/deeplsd.dlsd");
}

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

class CliRules : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::exists(deeplsd())) << deeplsd();
    dir_ = fs::temp_directory_path() / ("dlsd_cli_rules_" + std::to_string(::getpid()) + "_" +
                                        ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string p(const std::string& name) const { return (dir_ / name).string(); }

  // Runs `deeplsd ARGS` (stdin from `in` when given); stdout and stderr are kept apart.
  int run(const std::string& args, const std::string& in = "") {
    const std::string cmd = deeplsd() + " " + args + " >" + p("stdout") + " 2>" + p("stderr") +
                            (in.empty() ? " </dev/null" : " <" + in);
    const int rc = std::system(cmd.c_str());
    out_ = slurp(p("stdout"));
    err_ = slurp(p("stderr"));
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }

  // A 200 x 200 image with a vertical step between columns 99 and 100 (0 left, v right).
  static cv::Mat step(int type, double v) {
    cv::Mat m(200, 200, type, cv::Scalar(0));
    m.colRange(100, 200).setTo(cv::Scalar::all(v));
    return m;
  }
  std::string step_png() {
    const std::string f = p("step.png");
    dlsd::io::codec::write(f, step(CV_8U, 200));
    return f;
  }

  fs::path dir_;
  std::string out_, err_;
};

const char* kFast = " --device cpu --max-side 256 ";

// ---- 1. damaged images ----

TEST_F(CliRules, TruncatedJpegIsAnErrorNamingTheFile) {
  cv::Mat m = step(CV_8U, 200);
  cv::randu(m.colRange(0, 50), 0, 255);  // texture, so that the cut lands inside the entropy data
  const std::vector<uchar> buf = dlsd::io::codec::encode(".jpg", m);
  const std::string whole = p("whole.jpg"), cut = p("cut.jpg");
  std::ofstream(whole, std::ios::binary)
      .write(reinterpret_cast<const char*>(buf.data()), std::streamsize(buf.size()));
  std::ofstream(cut, std::ios::binary)
      .write(reinterpret_cast<const char*>(buf.data()), std::streamsize(buf.size() / 2));
  EXPECT_EQ(run("lsd -q " + whole + " -o " + p("w.json")), 0) << err_;
  EXPECT_EQ(run("lsd -q " + cut + " -o " + p("c.json")), 2) << err_;
  EXPECT_NE(err_.find(cut), std::string::npos) << err_;
  EXPECT_NE(err_.find("Premature end of JPEG file"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(p("c.json")));
  // A batch names the file, writes the others and ends with exit 2.
  fs::create_directories(p("batch"));
  fs::copy_file(whole, p("batch/a.jpg"));
  fs::copy_file(cut, p("batch/b.jpg"));
  EXPECT_EQ(run("lsd -q " + p("batch") + " -o " + p("out")), 2) << err_;
  EXPECT_NE(err_.find(p("batch/b.jpg")), std::string::npos) << err_;
  EXPECT_TRUE(fs::exists(p("out/a.json")));
  EXPECT_FALSE(fs::exists(p("out/b.json")));
  // --allow-damaged: decoded, with a warning that names the file.
  EXPECT_EQ(run("lsd -q --allow-damaged " + cut + " -o " + p("c.json")), 0) << err_;
  EXPECT_NE(err_.find("warning: damaged JPEG " + cut), std::string::npos) << err_;
  if (have_model()) {
    EXPECT_EQ(run(std::string("detect -q") + kFast + cut + " -o " + p("d.json")), 2) << err_;
    EXPECT_NE(err_.find(cut), std::string::npos) << err_;
  }
}

// ---- 2. segment files of another image size ----

TEST_F(CliRules, RefineRefusesSegmentsOfAnotherImageSize) {
  dlsd::Image<float> df(320, 240), af(320, 240);
  for (int y = 0; y < 240; ++y)
    for (int x = 0; x < 320; ++x)
      df(x, y) = std::min(5.0f, std::abs(float(x) - 160.f)), af(x, y) = 1.5707964f;
  dlsd::io::write_pfm(p("df.pfm"), df.view());
  dlsd::io::write_pfm(p("af.pfm"), af.view());
  dlsd::io::LinesFile big;
  big.width = 640;
  big.height = 480;
  big.lines = {{320, 20, 320, 460}};
  dlsd::io::write_lines(p("big.json"), big);
  const std::string fields = " --df " + p("df.pfm") + " --af " + p("af.pfm") + " --no-vp -q ";
  EXPECT_EQ(run("refine --lines " + p("big.json") + fields + "-o " + p("r.json")), 2) << err_;
  EXPECT_NE(err_.find("640x480"), std::string::npos) << err_;
  EXPECT_NE(err_.find("320x240"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(p("r.json")));
  dlsd::io::LinesFile ok = big;
  ok.width = 320;
  ok.height = 240;
  ok.lines = {{160, 20, 160, 220}};
  dlsd::io::write_lines(p("ok.json"), ok);
  EXPECT_EQ(run("refine --lines " + p("ok.json") + fields + "-o " + p("r.json")), 0) << err_;
  dlsd::io::write_lines(p("nosize.csv"), ok);  // .csv carries no size: accepted
  EXPECT_EQ(run("refine --lines " + p("nosize.csv") + fields + "-o " + p("r2.json")), 0) << err_;
}

// ---- 3. output paths ----

TEST_F(CliRules, OutputPathRules) {
  const std::string img = step_png();
  fs::create_directories(p("two"));
  fs::copy_file(img, p("two/a.png"));
  fs::copy_file(img, p("two/b.png"));
  // One input: an unknown extension is a usage error, not a folder.
  EXPECT_EQ(run("lsd -q " + img + " -o " + p("c.xml")), 1) << err_;
  EXPECT_FALSE(fs::exists(p("c.xml")));
  // --format and the extension must agree.
  EXPECT_EQ(run("lsd -q " + img + " -o " + p("x.json") + " --format csv"), 1) << err_;
  EXPECT_NE(err_.find("--format"), std::string::npos) << err_;
  EXPECT_FALSE(fs::exists(p("x.json")));
  EXPECT_EQ(run("lsd -q " + img + " -o " + p("x.csv") + " --format csv"), 0) << err_;
  EXPECT_EQ(slurp(p("x.csv")).rfind("x1,y1,x2,y2", 0), 0u);
  // A batch writes into a folder: '-' or a file name are usage errors, nothing is created.
  EXPECT_EQ(run("lsd -q " + p("two") + " -o -"), 1) << err_;
  EXPECT_FALSE(fs::exists(p("-")));
  EXPECT_EQ(run("lsd -q " + p("two") + " -o " + p("o.json")), 1) << err_;
  EXPECT_EQ(run("lsd -q " + p("two") + " -o " + p("folder") + " --format txt"), 0) << err_;
  EXPECT_TRUE(fs::exists(p("folder/a.txt")));
  if (have_model()) {
    EXPECT_EQ(run(std::string("detect -q") + kFast + p("two") + " -o " + p("d") + " --draw " + p("one.png")),
              1)
        << err_;
    EXPECT_FALSE(fs::exists(p("one.png")));
    EXPECT_FALSE(fs::exists(p("d")));
    EXPECT_EQ(run(std::string("detect -q") + kFast + img + " -o " + p("c.xml")), 1) << err_;
    EXPECT_FALSE(fs::exists(p("c.xml")));
    EXPECT_EQ(run(std::string("detect -q") + kFast + img + " -o " + p("y.json") + " --format npy"), 1)
        << err_;
    EXPECT_EQ(run(std::string("detect -q") + kFast + img + " -o " + p("y.json") + " --draw " + p("ov.xml")),
              1)
        << err_;
  }
}

// ---- 4. standard streams ----

TEST_F(CliRules, StandardInputAndOutput) {
  const std::string img = step_png();
  EXPECT_EQ(run("lsd -q - -o - --format csv", img), 0) << err_;
  EXPECT_EQ(out_.rfind("x1,y1,x2,y2", 0), 0u) << out_;
  EXPECT_NE(out_.find('\n'), std::string::npos);
  EXPECT_FALSE(fs::exists("-"));
  EXPECT_EQ(run("lsd -q /dev/stdin -o " + p("s.json"), img), 0) << err_;
  EXPECT_FALSE(dlsd::io::read_lines(p("s.json")).lines.empty());
  EXPECT_EQ(run("lsd - -o - --format npy", img), 1) << "binary .npy on standard output";
  EXPECT_EQ(run("lsd - " + img + " -o " + p("o")), 1) << "'-' with other inputs";
  if (have_model()) {
    EXPECT_EQ(run(std::string("detect -q") + kFast + "- -o -", img), 0) << err_;
    const auto j = nlohmann::json::parse(out_);
    EXPECT_EQ(j.at("width"), 200);
    EXPECT_FALSE(j.at("lines").empty());
    EXPECT_EQ(run(std::string("detect -q") + kFast + "- -o - --format txt", img), 0) << err_;
    EXPECT_GT(std::atoi(out_.c_str()), 0) << out_;
  }
}

// ---- 5. pixel data ----

// Mean x of the segments in a lines file (-1 when there are none).
double mean_x(const std::string& path, std::size_t* count = nullptr) {
  const auto f = dlsd::io::read_lines(path);
  if (count) *count = f.lines.size();
  double s = 0;
  for (const auto& l : f.lines) s += (l.x1 + l.x2) / 2;
  return f.lines.empty() ? -1 : s / double(f.lines.size());
}

TEST_F(CliRules, SixteenBitAndFloatImagesByTheirRange) {
  // 12-bit data in a 16-bit PNG: a step 0 -> 1000 (of 4095) is 3 gray levels when shifted to 8 bits.
  dlsd::io::codec::write(p("s16.png"), step(CV_16U, 1000));
  std::size_t n = 0;
  EXPECT_EQ(run("lsd -q " + p("s16.png") + " -o " + p("a.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("a.json"), &n), 99.5, 1.0);
  EXPECT_GE(n, 1u);
  EXPECT_EQ(run("lsd -q --pixel-range full " + p("s16.png") + " -o " + p("b.json")), 0) << err_;
  mean_x(p("b.json"), &n);
  EXPECT_EQ(n, 0u) << "--pixel-range full keeps 65535 = white";
  EXPECT_EQ(run("lsd -q --pixel-range bogus " + p("s16.png") + " -o " + p("c.json")), 1);
  // A float image (PFM) in [0, 1].
  dlsd::Image<float> f(200, 200);
  for (int y = 0; y < 200; ++y)
    for (int x = 0; x < 200; ++x) f(x, y) = x < 100 ? 0.1f : 0.6f;
  dlsd::io::write_pfm(p("f.pfm"), f.view());
  EXPECT_EQ(run("lsd -q " + p("f.pfm") + " -o " + p("f.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("f.json"), &n), 99.5, 1.0);
  EXPECT_GE(n, 1u);
}

TEST_F(CliRules, UnsupportedFormatsAreNamedWithTheSupportedOnes) {
  // Formats OpenCV's imgcodecs read but the project's own codecs do not (issue 19).
  std::ofstream(p("a.tif"), std::ios::binary) << std::string("II*\0\x08\0\0\0", 8) << std::string(64, '\0');
  EXPECT_EQ(run("lsd -q " + p("a.tif") + " -o " + p("t.json")), 2);
  EXPECT_NE(err_.find("TIFF images are not supported: " + p("a.tif")), std::string::npos) << err_;
  EXPECT_NE(err_.find("PNG, JPEG"), std::string::npos) << err_;
}

TEST_F(CliRules, TransparentPixelsAreCompositedOnWhite) {
  // Left half transparent, holding a hidden step at column 50; right half opaque gray 100.
  cv::Mat m(200, 200, CV_8UC4, cv::Scalar(0, 0, 0, 0));
  m(cv::Rect(50, 0, 50, 200)).setTo(cv::Scalar(255, 255, 255, 0));
  m(cv::Rect(100, 0, 100, 200)).setTo(cv::Scalar(100, 100, 100, 255));
  dlsd::io::codec::write(p("rgba.png"), m);
  EXPECT_EQ(run("lsd -q " + p("rgba.png") + " -o " + p("a.json")), 0) << err_;
  const auto lf = dlsd::io::read_lines(p("a.json"));
  ASSERT_FALSE(lf.lines.empty()) << "the opaque edge at column 99.5";
  for (const auto& l : lf.lines)
    EXPECT_NEAR((l.x1 + l.x2) / 2, 99.5, 1.5) << "a line in the transparent area";
}

// ---- 6. one coordinate frame ----

TEST_F(CliRules, PixelCentreFrameEverywhere) {
  // The step between columns 99 and 100 lies at x = 99.5 in the pixel-centre frame.
  const std::string img = step_png();
  EXPECT_EQ(run("lsd -q " + img + " -o " + p("a.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("a.json")), 99.5, 0.05) << "lsd (pytlsd's variant, sub-sampled by 0.8)";
  EXPECT_EQ(run("lsd -q --classic " + img + " -o " + p("b.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("b.json")), 99.5, 0.05) << "lsd --classic";
  // At scale 0.5 the frame is still exact; the coarse gradient itself localizes the step to 0.06.
  EXPECT_EQ(run("lsd -q --scale 0.5 " + img + " -o " + p("c.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("c.json")), 99.5, 0.1) << "lsd --scale 0.5";
  EXPECT_EQ(run("lsd -q --scale 0.5 --frame pytlsd " + img + " -o " + p("c2.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("c2.json")) - mean_x(p("c.json")), 1.0, 1e-9) << "pytlsd: + 0.5 / scale";
  EXPECT_EQ(run("lsd -q --frame pytlsd " + img + " -o " + p("d.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("d.json")), 99.5 + 0.5 / 0.8, 0.05) << "pytlsd's own numbers";
  EXPECT_EQ(run("lsd -q --frame lsd16 --classic " + img + " -o " + p("e.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("e.json")), 99.5, 0.05);
  EXPECT_EQ(run("lsd -q --frame middle " + img + " -o " + p("f.json")), 1);
  if (!have_model()) return;
  EXPECT_EQ(run(std::string("detect -q") + kFast + img + " -o " + p("g.json")), 0) << err_;
  EXPECT_NEAR(mean_x(p("g.json")), 99.5, 0.05) << "detect";
  EXPECT_EQ(run(std::string("detect -q") + kFast + img + " -o " + p("h.json") + " --frame pytlsd"), 0)
      << err_;
  EXPECT_NEAR(mean_x(p("h.json")), 100.0, 0.05) << "detect --frame pytlsd";
}

TEST_F(CliRules, ModelsTrainedInPytlsdsFrameAreCorrected) {
  if (!have_model()) GTEST_SKIP() << "no bundled model";
  // The bundled network tagged as trained on pytlsd's lines (as convert-weights tags the official
  // checkpoints): the same fields, so before the steps that read the image (the gradient fit and
  // the end extension) its lines are the bundled model's moved by -0.5 px, with the same scores.
  auto w = dlsd::net::load_weights(dlsd::test::source_dir() + "/models/deeplsd.dlsd");
  ASSERT_EQ(w.frame, dlsd::net::LineFrame::PixelCenter);
  w.frame = dlsd::net::LineFrame::Pytlsd;
  dlsd::net::save_weights(p("pytlsd.dlsd"), w, dlsd::net::WeightDtype::F16);
  const std::string img = p("crop.png");  // 256 x 256, processed at its own size: the fields' pixels
  dlsd::io::codec::write(img, dlsd::io::codec::read(dlsd::test::source_dir() + "/assets/building.jpg",
                                                     dlsd::io::codec::Read::Gray)(cv::Rect(300, 200, 256, 256)));
  const std::string opts = " -q --device cpu --max-side 0 --no-grad-fit --no-extend ";
  ASSERT_EQ(run("detect" + opts + img + " -o " + p("a.json")), 0) << err_;
  ASSERT_EQ(run("detect" + opts + img + " -o " + p("b.json") + " --weights " + p("pytlsd.dlsd")), 0) << err_;
  const auto a = dlsd::io::read_lines(p("a.json")), b = dlsd::io::read_lines(p("b.json"));
  ASSERT_EQ(a.lines.size(), b.lines.size());
  ASSERT_FALSE(a.lines.empty());
  for (std::size_t i = 0; i < a.lines.size(); ++i) {
    EXPECT_NEAR(b.lines[i].x1, a.lines[i].x1 - 0.5, 1e-6) << i;
    EXPECT_NEAR(b.lines[i].y2, a.lines[i].y2 - 0.5, 1e-6) << i;
    EXPECT_NEAR(b.scores[i], a.scores[i], 1e-9) << i;
  }
}

// ---- 7. scores in every format ----

TEST_F(CliRules, ScoresInEveryFormat) {
  const std::string img = step_png();
  ASSERT_EQ(run("lsd -q " + img + " -o " + p("a.json")), 0) << err_;
  const auto j = nlohmann::json::parse(slurp(p("a.json")));
  ASSERT_TRUE(j.contains("scores"));
  EXPECT_FALSE(j.contains("nfa")) << "one key name for the score";
  const auto ref = dlsd::io::read_lines(p("a.json"));
  ASSERT_FALSE(ref.lines.empty());
  for (const char* ext : {"csv", "txt", "npy"}) {
    const std::string f = p(std::string("a.") + ext);
    ASSERT_EQ(run("lsd -q " + img + " -o " + f), 0) << err_;
    const auto got = dlsd::io::read_lines(f);
    ASSERT_EQ(got.scores.size(), ref.lines.size()) << ext;
    for (std::size_t i = 0; i < got.scores.size(); ++i)
      EXPECT_NEAR(got.scores[i], ref.scores[i], 1e-4) << ext;
  }
  EXPECT_NE(slurp(p("a.npy")).find("'shape': (" + std::to_string(ref.lines.size()) + ", 5)"),
            std::string::npos);
  ASSERT_EQ(run("lsd -q --plain-npy " + img + " -o " + p("b.npy")), 0) << err_;
  EXPECT_NE(slurp(p("b.npy")).find(", 2, 2)"), std::string::npos);
  EXPECT_TRUE(dlsd::io::read_lines(p("b.npy")).scores.empty());
  ASSERT_EQ(run("lsd --help"), 0);
  EXPECT_NE(out_.find("-log10(NFA)"), std::string::npos);
  if (!have_model()) return;
  ASSERT_EQ(run("detect --help"), 0);
  EXPECT_NE(out_.find("-log10(NFA)"), std::string::npos);
  EXPECT_NE(out_.find("--rank"), std::string::npos);
  // --max-lines 1 keeps the longest with --rank length, the best score with --rank score.
  const std::string b = dlsd::test::source_dir() + "/assets/building.jpg";
  ASSERT_EQ(run(std::string("detect -q") + kFast + b + " -o " + p("all.json")), 0) << err_;
  const auto all = dlsd::io::read_lines(p("all.json"));
  ASSERT_GT(all.lines.size(), 10u);
  std::size_t longest = 0, best = 0;
  for (std::size_t i = 0; i < all.lines.size(); ++i) {
    if (all.lines[i].length() > all.lines[longest].length()) longest = i;
    if (all.scores[i] > all.scores[best]) best = i;
  }
  ASSERT_EQ(run(std::string("detect -q") + kFast + b + " -o " + p("l.json") + " --max-lines 1 --rank length"),
            0);
  const auto l = dlsd::io::read_lines(p("l.json"));
  ASSERT_EQ(l.lines.size(), 1u);
  EXPECT_NEAR(l.lines[0].length(), all.lines[longest].length(), 1e-6);
  ASSERT_EQ(run(std::string("detect -q") + kFast + b + " -o " + p("s.json") + " --max-lines 1"), 0);
  const auto sc = dlsd::io::read_lines(p("s.json"));
  ASSERT_EQ(sc.scores.size(), 1u);
  EXPECT_NEAR(sc.scores[0], all.scores[best], 1e-6);
  EXPECT_EQ(run(std::string("detect -q") + kFast + b + " -o " + p("x.json") + " --rank width"), 1);
}

TEST_F(CliRules, ScoresDescribeTheFinalSegments) {
  if (!have_model()) GTEST_SKIP() << "no bundled model";
  // Without the fits the scores are LSD's own; with them each segment that moved is measured
  // again where it ended, so its score changes, and one that did not move keeps LSD's. With
  // --faint-min-score 0: by default the fits also decide which short faint segments stay
  // (docs/detect.md "Judged at the final segment"), and the rows would not pair up.
  const std::string b = dlsd::test::source_dir() + "/assets/building.jpg";
  const std::string rows = " --faint-min-score 0";
  ASSERT_EQ(run(std::string("detect -q") + kFast + b + " -o " + p("raw.json") + " --no-df-fit --no-grad-fit" +
                rows),
            0);
  ASSERT_EQ(run(std::string("detect -q") + kFast + b + " -o " + p("fit.json") + rows), 0);
  const auto raw = dlsd::io::read_lines(p("raw.json")), fit = dlsd::io::read_lines(p("fit.json"));
  ASSERT_EQ(raw.lines.size(), fit.lines.size());
  std::size_t moved = 0, changed = 0;
  for (std::size_t i = 0; i < raw.lines.size(); ++i) {
    const auto &r = raw.lines[i], &f = fit.lines[i];
    const bool same = r.x1 == f.x1 && r.y1 == f.y1 && r.x2 == f.x2 && r.y2 == f.y2;
    if (same) {
      EXPECT_NEAR(fit.scores[i], raw.scores[i], 1e-9) << i;
    }
    moved += !same;
    changed += std::abs(fit.scores[i] - raw.scores[i]) > 1e-6;
  }
  EXPECT_GT(moved, raw.lines.size() / 4);
  EXPECT_GT(changed, moved / 4) << "the scores of moved segments were not measured again";
}

// ---- 8. quiet and vocabulary ----

TEST_F(CliRules, QuietBatchesAreQuiet) {
  const std::string img = step_png();
  fs::create_directories(p("two"));
  fs::copy_file(img, p("two/a.png"));
  fs::copy_file(img, p("two/b.png"));
  EXPECT_EQ(run("lsd -q " + p("two") + " -o " + p("o")), 0);
  EXPECT_EQ(err_, "");
  if (have_model()) {
    EXPECT_EQ(run(std::string("detect -q") + kFast + p("two") + " -o " + p("d")), 0);
    EXPECT_EQ(err_, "");
    EXPECT_EQ(run(std::string("fields -q") + kFast + img + " --df " + p("df.pfm")), 0) << err_;
    EXPECT_EQ(err_, "");
  }
  dlsd::io::LinesFile lf;
  lf.width = lf.height = 200;
  lf.lines = {{0, 0, 199, 10}, {0, 199, 199, 189}, {10, 0, 20, 199}, {190, 0, 180, 199}};
  dlsd::io::write_lines(p("l.json"), lf);
  EXPECT_EQ(run("vp -q " + p("l.json") + " -o " + p("v.json")), 0) << err_;
  EXPECT_EQ(err_, "");
}

TEST_F(CliRules, OneVocabulary) {
  ASSERT_EQ(run("eval --help"), 0);
  EXPECT_NE(out_.find("-o,--output"), std::string::npos) << out_;
  ASSERT_EQ(run("gt --help"), 0);
  EXPECT_NE(out_.find("--threads"), std::string::npos);
  EXPECT_EQ(out_.find("-j,"), std::string::npos) << out_;
  ASSERT_EQ(run("refine --help"), 0);
  EXPECT_NE(out_.find("--threads INT=0"), std::string::npos) << out_;
  // Library option names are translated into the command's flags.
  EXPECT_EQ(run("lsd -q --scale -1 " + step_png() + " -o " + p("a.json")), 1);
  EXPECT_NE(err_.find("--scale"), std::string::npos) << err_;
  if (have_model()) {
    EXPECT_EQ(run(std::string("detect -q") + kFast + step_png() + " -o " + p("a.json") + " --max-lines -1"),
              1);
    EXPECT_NE(err_.find("--max-lines"), std::string::npos) << err_;
    EXPECT_EQ(err_.find("max_lines"), std::string::npos) << err_;
  }
}

}  // namespace
