// Batch helpers of the CLI: input expansion, sharding, collision-free output names.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <set>

#include "batch.hpp"
#include "dlsd/error.hpp"

namespace fs = std::filesystem;
using namespace dlsd::cli;

TEST(Batch, OutputNamesNeverCollide) {
  // Strecha's layout: the parent folder is always "images", so one parent is not enough.
  const std::vector<std::string> in{"strecha/fountain/images/0000.jpg", "strecha/herzjesu/images/0000.jpg",
                                    "strecha/herzjesu/images/0001.jpg", "other/a.png", "more/a.jpg"};
  const auto out = output_paths(in, "out", ".json");
  ASSERT_EQ(out.size(), in.size());
  EXPECT_EQ(std::set<std::string>(out.begin(), out.end()).size(), in.size());
  EXPECT_EQ(out[0], "out/fountain__images__0000.json");
  EXPECT_EQ(out[2], "out/0001.json");  // unique stems stay short
  EXPECT_EQ(out[3], "out/other__a.json");
}

TEST(Batch, ShardsPartitionTheInputs) {
  std::vector<std::string> items;
  for (int i = 0; i < 23; ++i) items.push_back("img" + std::to_string(i));
  std::set<std::string> all;
  std::size_t total = 0;
  for (int s = 0; s < 4; ++s) {
    const auto part = apply_shard(items, parse_shard(std::to_string(s) + "/4"));
    total += part.size();
    all.insert(part.begin(), part.end());
  }
  EXPECT_EQ(total, items.size());
  EXPECT_EQ(all.size(), items.size());
  EXPECT_THROW(parse_shard("4/4"), dlsd::Error);
  EXPECT_THROW(parse_shard("x"), dlsd::Error);
}

TEST(Batch, ExpandsFoldersAndListFiles) {
  const auto d = fs::temp_directory_path() / ("dlsd_batch_" + std::to_string(::getpid()));
  fs::create_directories(d / "sub");
  for (auto n : {"a.jpg", "b.png", "notes.txt", "sub/c.jpg"}) std::ofstream(d / n) << "x";
  const auto flat = expand_inputs({d.string()}, false);
  EXPECT_EQ(flat.size(), 2u);
  EXPECT_EQ(expand_inputs({d.string()}, true).size(), 3u);
  std::ofstream(d / "list.lst") << "a.jpg\n# comment\n\nsub/c.jpg\n";
  EXPECT_EQ(expand_inputs({(d / "list.lst").string()}).size(), 2u);
  EXPECT_THROW(expand_inputs({(d / "missing.jpg").string()}), dlsd::Error);
  fs::remove_all(d);
}
