// Slow checkpoint test (label slow): needs /usr/bin/python3 with torch, else skipped.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "dlsd/net/architecture.hpp"
#include "dlsd/net/torch_checkpoint.hpp"
#include "support/test_paths.hpp"

using namespace dlsd::net;

// Slow path (label slow): needs /usr/bin/python3 with torch; writes a full-width checkpoint
// (34 MB, 144 entries, as the official files) and converts it.
TEST(NetTorchCheckpointSlow, FullWidthFromPyTorch) {
  if (std::system("/usr/bin/python3 -c 'import torch' > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "no python3 torch";
  const auto dir = std::filesystem::temp_directory_path() / "dlsd_test_full_ckpt";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "deeplsd_full.tar").string();
  const std::string cmd = "/usr/bin/python3 " + dlsd::test::source_dir() +
                          "/tools/make_net_fixtures.py --full-checkpoint " + path;
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  CheckpointInfo info;
  const Weights w = load_torch_checkpoint(path, &info);
  EXPECT_EQ(w.config, NetConfig::full());
  EXPECT_EQ(info.skipped_num_batches_tracked, 20);
  const Weights want = random_weights(NetConfig::full(), 13, InitKind::Fixture);
  ASSERT_EQ(w.tensors.size(), want.tensors.size());
  for (size_t i = 0; i < w.tensors.size(); ++i) {
    EXPECT_EQ(w.tensors[i].name, want.tensors[i].name);
    EXPECT_EQ(w.tensors[i].data, want.tensors[i].data) << w.tensors[i].name;
  }
  std::filesystem::remove_all(dir);
}
