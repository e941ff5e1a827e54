// `deeplsd refine` and `deeplsd vp` end to end: the CLI writes what the library computes, and
// the usual user errors give the documented exit codes. $DLSD_DEEPLSD overrides the binary.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "dlsd/gt/rasterize.hpp"
#include "dlsd/io/lines_io.hpp"
#include "dlsd/io/pfm.hpp"
#include "dlsd/fields/orientation.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/refine/df_fit.hpp"
#include "dlsd/refine/grad_fit.hpp"
#include "dlsd/refine/refine.hpp"
#include "ref_data.hpp"

namespace fs = std::filesystem;

namespace dlsd::refine {
namespace {

std::string deeplsd() {
  if (const char* e = std::getenv("DLSD_DEEPLSD")) return e;
  const char* b = std::getenv("DLSD_TEST_BINARY_DIR");
  return std::string(b ? b : ".") + "/deeplsd";
}

int run(const std::string& args) {
  const int rc = std::system((deeplsd() + " " + args + " > /dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

struct Files {
  fs::path dir;
  Segments in;
  Image<float> df, af;
  std::string p(const char* name) const { return (dir / name).string(); }
};

// Three families of segments towards 3 VPs, perturbed, with their fields as PFM and a CSV.
Files make_files() {
  Files f;
  f.dir = fs::temp_directory_path() / ("dlsd_refine_cli_" + std::to_string(::getpid()));
  fs::remove_all(f.dir);
  fs::create_directories(f.dir);
  const Vp vps[3] = {{-400, 170, 1}, {320, 3800, 1}, {700, 170, 1}};
  Segments truth;
  for (int i = 0; i < 36; ++i) {
    const Vp& v = vps[i % 3];
    const double mx = 40 + (i * 37) % 240, my = 30 + (i * 53) % 180, L = 40;
    const double dx = v[0] - mx, dy = v[1] - my, n = std::hypot(dx, dy);
    truth.push_back(
        {mx - 0.5 * L * dx / n, my - 0.5 * L * dy / n, mx + 0.5 * L * dx / n, my + 0.5 * L * dy / n});
    const double s = (i % 2 ? 0.7 : -0.7);
    f.in.push_back({truth.back().x1 - s * dy / n, truth.back().y1 + s * dx / n, truth.back().x2 - s * dy / n,
                    truth.back().y2 + s * dx / n});
  }
  gt::Raster r = gt::rasterize(truth, 320, 240, {});
  for (float& v : r.df.vec()) v = std::min(v, 5.0f);
  f.df = std::move(r.df);
  f.af = std::move(r.af);
  io::write_pfm(f.p("df.pfm"), f.df.view());
  io::write_pfm(f.p("af.pfm"), f.af.view());
  io::LinesFile lf;
  lf.lines = f.in;
  io::write_lines(f.p("in.csv"), lf);
  f.in = io::read_lines(f.p("in.csv")).lines;  // exactly what the CLI will read
  return f;
}

TEST(RefineCli, WritesTheLibraryResult) {
  if (!fs::exists(deeplsd())) GTEST_SKIP() << deeplsd() << " not built";
  const Files f = make_files();
  for (bool vp : {false, true}) {
    const std::string out = f.p(vp ? "out_vp.json" : "out.json");
    ASSERT_EQ(run("refine -q --lines " + f.p("in.csv") + " -o " + out + " --df " + f.p("df.pfm") + " --af " +
                  f.p("af.pfm") + (vp ? " --vps " + f.p("vps.json") : std::string(" --no-vp"))),
              0);
    Options o;
    o.use_vps = vp;
    const Result want = refine(f.df.view(), f.af.view(), f.in, o);
    const io::LinesFile got = io::read_lines(out);
    ASSERT_EQ(got.lines.size(), want.lines.size());
    for (std::size_t i = 0; i < want.lines.size(); ++i)
      EXPECT_LT(test::seg_diff(got.lines[i], want.lines[i]), 1e-9);
    EXPECT_EQ(got.width, 320);
    if (vp) {
      ASSERT_EQ(got.extra.count("vp"), 1u);
      std::ifstream js(f.p("vps.json"));
      const nlohmann::json j = nlohmann::json::parse(js);
      EXPECT_EQ(j.at("vps").size(), want.vps.size());
      EXPECT_EQ(j.at("assignment").size(), f.in.size());
    }
  }
  // --df-fit: what the library's refinement followed by its DF fit gives (the fit's own accuracy
  // is tested in refine_df_fit_test).
  {
    const std::string out = f.p("out_fit.json");
    ASSERT_EQ(run("refine -q --no-vp --df-fit --lines " + f.p("in.csv") + " -o " + out + " --df " +
                  f.p("df.pfm") + " --af " + f.p("af.pfm")),
              0);
    Options o;
    o.use_vps = false;
    const Segments want =
        fit_to_distance_field(f.df.view(), refine(f.df.view(), f.af.view(), f.in, o).lines).lines;
    const io::LinesFile got = io::read_lines(out);
    ASSERT_EQ(got.lines.size(), want.size());
    for (std::size_t i = 0; i < want.size(); ++i) EXPECT_LT(test::seg_diff(got.lines[i], want[i]), 1e-9);
  }
  // --image --grad-fit: the AF oriented by the image, refinement, then the gradient fit (its own
  // accuracy is tested in refine_grad_fit_test). The image has an edge along every DF line.
  {
    Image<std::uint8_t> gray(f.df.width(), f.df.height());
    for (int y = 0; y < gray.height(); ++y)
      for (int x = 0; x < gray.width(); ++x) gray(x, y) = std::uint8_t(f.df(x, y) < 1.0f ? 200 : 60);
    io::save_image(f.p("img.png"), gray.data(), gray.width(), gray.height(), 1);
    const std::string out = f.p("out_grad.json");
    ASSERT_EQ(run("refine -q --no-vp --grad-fit --image " + f.p("img.png") + " --lines " + f.p("in.csv") +
                  " -o " + out + " --df " + f.p("df.pfm") + " --af " + f.p("af.pfm")),
              0);
    Options o;
    o.use_vps = false;
    const Image<float> af = fields::oriented_level_angle(f.af.view(), gray.view(), false);
    const GradFitResult want = fit_to_image_gradient(gray.view(), refine(f.df.view(), af.view(), f.in, o).lines);
    const io::LinesFile got = io::read_lines(out);
    ASSERT_EQ(got.lines.size(), want.lines.size());
    for (std::size_t i = 0; i < want.lines.size(); ++i)
      EXPECT_LT(test::seg_diff(got.lines[i], want.lines[i]), 1e-9);
    // --grad-fit without --image is a usage error.
    EXPECT_EQ(run("refine --grad-fit --lines " + f.p("in.csv") + " -o " + f.p("new.json") + " --df " +
                  f.p("df.pfm") + " --af " + f.p("af.pfm")),
              1);
  }
  // Existing output without --overwrite, missing fields, bad preset: usage errors (exit 1).
  const std::string fields = " --df " + f.p("df.pfm") + " --af " + f.p("af.pfm");
  EXPECT_EQ(run("refine --lines " + f.p("in.csv") + " -o " + f.p("out.json") + fields), 1);
  EXPECT_EQ(run("refine --lines " + f.p("in.csv") + " -o " + f.p("new.json")), 1);
  EXPECT_EQ(run("refine --lines " + f.p("in.csv") + " -o " + f.p("new.json") + fields + " --preset nope"), 1);
  // Missing input file: bad input (exit 2).
  EXPECT_EQ(run("refine --lines " + f.p("missing.csv") + " -o " + f.p("new.json") + fields), 2);
  fs::remove_all(f.dir);
}

TEST(VpCli, JsonHasVpsAndAssignment) {
  if (!fs::exists(deeplsd())) GTEST_SKIP() << deeplsd() << " not built";
  const Files f = make_files();
  ASSERT_EQ(run("vp " + f.p("in.csv") + " -o " + f.p("vps.json") + " --min-support 5"), 0);
  std::ifstream js(f.p("vps.json"));
  const nlohmann::json j = nlohmann::json::parse(js);
  VpOptions o;
  o.min_support = 5;
  const VpResult want = detect_vps(f.in, o);
  ASSERT_EQ(j.at("vps").size(), want.vps.size());
  EXPECT_GE(want.vps.size(), 3u);
  for (std::size_t k = 0; k < want.vps.size(); ++k)
    for (std::size_t q = 0; q < 3; ++q) EXPECT_DOUBLE_EQ(j["vps"][k][q].get<double>(), want.vps[k][q]);
  EXPECT_EQ(j.at("assignment").get<std::vector<int>>(), want.assignment);
  EXPECT_EQ(run("vp " + f.p("in.csv") + " -o " + f.p("vps.json")), 1);  // exists
  EXPECT_EQ(run("vp " + f.p("missing.csv")), 2);
  fs::remove_all(f.dir);
}

}  // namespace
}  // namespace dlsd::refine
