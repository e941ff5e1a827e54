// `deeplsd lsd` end to end: --classic on the exact gray input of the LSD 1.6 reference
// (written as PGM so that no colour conversion is involved) reproduces ipol-1.6/ as printed;
// exit codes for the usual user errors.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/core.hpp>
#include <string>

#include "dlsd/io/codec.hpp"
#include "dlsd/io/lines_io.hpp"
#include "lsd_match.hpp"
#include "support/test_paths.hpp"

namespace fs = std::filesystem;

namespace {

std::string deeplsd() {
  const char* b = std::getenv("DLSD_TEST_BINARY_DIR");
  return std::string(b ? b : ".") + "/deeplsd";
}

int run(const std::string& args) {
  const int rc = std::system((deeplsd() + " " + args + " 2>/dev/null").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

fs::path temp_dir() {
  fs::path d = fs::temp_directory_path() / ("dlsd_lsd_cli_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

}  // namespace

TEST(LsdCli, ClassicReproducesIpol16) {
  DLSD_REQUIRE_SHARED_DATA();
  ASSERT_TRUE(fs::exists(deeplsd())) << deeplsd();
  const fs::path d = temp_dir();
  const std::string sd = dlsd::test::shared_data();
  for (const std::string name : {"building", "P1020177"}) {
    const std::string src = fs::exists(sd + "/samples/" + name + ".jpg")
                                ? sd + "/samples/" + name + ".jpg"
                                : sd + "/yorkurban-val/images/" + name + ".jpg";
    const std::string pgm = (d / (name + ".pgm")).string(), out = (d / (name + ".json")).string();
    dlsd::io::codec::write(pgm, dlsd::io::codec::read(src, dlsd::io::codec::Read::Gray));
    ASSERT_EQ(run("lsd --classic -q --overwrite " + pgm + " -o " + out), 0);
    const dlsd::io::LinesFile f = dlsd::io::read_lines(out);
    const auto ref = dlsd::lsd::test::read_ref(sd + "/lsd-reference/ipol-1.6/" + name + ".txt");
    std::vector<dlsd::Segment> rs;
    for (const auto& r : ref) rs.push_back(r.seg);
    ASSERT_FALSE(rs.empty());
    EXPECT_GE(dlsd::lsd::test::matched_fraction(rs, f.lines), 0.95) << name;
    EXPECT_GE(dlsd::lsd::test::matched_fraction(f.lines, rs), 0.95) << name;
    EXPECT_NEAR(double(f.lines.size()), double(rs.size()), 0.03 * double(rs.size())) << name;
    EXPECT_GE(dlsd::lsd::test::identical_fraction(rs, f.lines, 1e-3), 0.9) << name;
    ASSERT_EQ(f.extra.count("widths"), 1u);
    EXPECT_EQ(f.extra.count("nfa"), 0u) << "the score is \"scores\", one key in every command";
    EXPECT_EQ(f.scores.size(), f.lines.size());
  }
  fs::remove_all(d);
}

TEST(LsdCli, ExitCodes) {
  ASSERT_TRUE(fs::exists(deeplsd())) << deeplsd();
  const fs::path d = temp_dir();
  const std::string img = (d / "a.pgm").string(), out = (d / "a.json").string();
  cv::Mat m(40, 40, CV_8U, cv::Scalar(0));
  m.colRange(20, 40).setTo(200);
  dlsd::io::codec::write(img, m);
  EXPECT_EQ(run("lsd -q " + img + " -o " + out), 0);
  EXPECT_EQ(run("lsd -q " + img + " -o " + out), 1) << "existing output without --overwrite";
  EXPECT_EQ(run("lsd -q --overwrite --scale -1 " + img + " -o " + out), 1) << "bad scale";
  EXPECT_EQ(run("lsd -q --overwrite --frame middle " + img + " -o " + out), 1) << "bad --frame";
  EXPECT_EQ(run("lsd -q --overwrite " + (d / "missing.png").string() + " -o " + out), 2) << "missing image";
  fs::remove_all(d);
}
