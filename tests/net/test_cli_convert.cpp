// `deeplsd convert-weights` end to end: runs the built executable (skipped when it has not been
// built) on the torch.save fixtures and checks the written .dlsd against the seeded generator.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "dlsd/net/architecture.hpp"
#include "dlsd/net/weights_io.hpp"
#include "support/test_paths.hpp"

namespace fs = std::filesystem;
using namespace dlsd::net;

namespace {

std::string exe() {
  const char* dir = std::getenv("DLSD_TEST_BINARY_DIR");
  return dir ? std::string(dir) + "/deeplsd" : std::string();
}

int run(const std::string& args) {
  const int rc = std::system((exe() + " " + args + " > /dev/null 2>&1").c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

}  // namespace

TEST(NetCliConvert, RoundTripAndExitCodes) {
  if (exe().empty() || !fs::exists(exe())) GTEST_SKIP() << "deeplsd executable not built";
  const fs::path dir = fs::temp_directory_path() / ("dlsd_test_cli_convert_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string in = dlsd::test::fixture("net/ckpt_micro.tar");
  const std::string out = (dir / "m.dlsd").string(), out16 = (dir / "m16.dlsd").string();
  ASSERT_EQ(run("convert-weights " + in + " " + out), 0);
  const Weights want = random_weights(NetConfig{{4, 8, 16, 32}, 5}, 14, InitKind::Fixture);
  const Weights got = load_weights(out);
  ASSERT_EQ(got.tensors.size(), want.tensors.size());
  for (size_t i = 0; i < got.tensors.size(); ++i) EXPECT_EQ(got.tensors[i].data, want.tensors[i].data) << i;
  EXPECT_EQ(got.frame, LineFrame::Pytlsd)
      << "a torch checkpoint is an official one: trained on pytlsd's lines";
  EXPECT_EQ(run("convert-weights " + in + " " + out), 1);                 // exists, no --overwrite
  EXPECT_EQ(run("convert-weights " + out + " " + out16 + " --fp16"), 0);  // .dlsd input, fp16 output
  WeightDtype dt{};
  EXPECT_EQ(load_weights(out16, &dt).frame, LineFrame::Pytlsd) << ".dlsd -> .dlsd keeps the frame";
  EXPECT_EQ(dt, WeightDtype::F16);
  EXPECT_EQ(
      run("convert-weights " + dlsd::test::fixture("net/manifest.json") + " " + (dir / "x.dlsd").string()),
      2);
  EXPECT_FALSE(fs::exists(dir / "x.dlsd"));
  EXPECT_EQ(run("convert-weights"), 1);  // missing arguments
  fs::remove_all(dir);
}
