// Batch helpers of the CLI: input expansion, sharding, collision-free output names.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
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

// --shard auto reads the scheduler's variables through the injected lookup.
dlsd::cli::EnvLookup fake_env(std::map<std::string, std::string> vars) {
  auto owned = std::make_shared<std::map<std::string, std::string>>(std::move(vars));
  return [owned](const char* k) -> const char* {
    const auto it = owned->find(k);
    return it == owned->end() ? nullptr : it->second.c_str();
  };
}

TEST(Batch, ShardAutoFromSlurmArrays) {
  auto shard = [](std::map<std::string, std::string> v) {
    const auto s = parse_shard("auto", fake_env(std::move(v)));
    return std::to_string(s.index) + "/" + std::to_string(s.count);
  };
  EXPECT_EQ(shard({{"SLURM_ARRAY_TASK_ID", "2"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}), "2/4");
  // --array=1-8: ids 1..8, MIN 1, MAX 8 (no COUNT) -> index id - 1 of 8.
  EXPECT_EQ(
      shard({{"SLURM_ARRAY_TASK_ID", "1"}, {"SLURM_ARRAY_TASK_MIN", "1"}, {"SLURM_ARRAY_TASK_MAX", "8"}}),
      "0/8");
  EXPECT_EQ(
      shard({{"SLURM_ARRAY_TASK_ID", "8"}, {"SLURM_ARRAY_TASK_MIN", "1"}, {"SLURM_ARRAY_TASK_MAX", "8"}}),
      "7/8");
  // --array=0-12:4: ids 0 4 8 12 -> 4 shards.
  EXPECT_EQ(shard({{"SLURM_ARRAY_TASK_ID", "8"},
                   {"SLURM_ARRAY_TASK_MIN", "0"},
                   {"SLURM_ARRAY_TASK_MAX", "12"},
                   {"SLURM_ARRAY_TASK_STEP", "4"}}),
            "2/4");
  EXPECT_EQ(
      shard({{"SLURM_ARRAY_TASK_ID", "3"}, {"SLURM_ARRAY_TASK_MIN", "1"}, {"SLURM_ARRAY_TASK_COUNT", "3"}}),
      "2/3");
  EXPECT_THROW(shard({{"SLURM_ARRAY_TASK_ID", "2"}}), dlsd::Error);  // no count
  EXPECT_THROW(shard({{"SLURM_ARRAY_TASK_ID", "x"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}), dlsd::Error);
  EXPECT_THROW(shard({{"SLURM_ARRAY_TASK_ID", "4"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}), dlsd::Error);
}

TEST(Batch, ShardAutoFromKubernetesIndexedJobs) {
  const auto s = parse_shard("auto", fake_env({{"JOB_COMPLETION_INDEX", "3"}, {"JOB_COMPLETIONS", "5"}}));
  EXPECT_EQ(s.index, 3);
  EXPECT_EQ(s.count, 5);
  EXPECT_THROW(parse_shard("auto", fake_env({{"JOB_COMPLETION_INDEX", "3"}})), dlsd::Error);
  try {
    parse_shard("auto", fake_env({}));
    FAIL() << "no scheduler must be an error";
  } catch (const dlsd::Error& e) {
    EXPECT_EQ(e.kind(), dlsd::ErrorKind::Usage);
    EXPECT_NE(std::string(e.what()).find("SLURM_ARRAY_TASK_ID"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("JOB_COMPLETION_INDEX"), std::string::npos);
  }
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
