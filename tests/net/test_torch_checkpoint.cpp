// torch.save checkpoint import: fixtures written by tools/make_net_fixtures.py with torch 1.13 from a
// model using the reference module names; the oracle is the seeded generator (random_weights),
// which the generator used for the checkpoint's tensors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"
#include "dlsd/net/torch_checkpoint.hpp"
#include "dlsd/net/weights_io.hpp"
#include "pickle.hpp"
#include "support/test_paths.hpp"
#include "zip_reader.hpp"

using namespace dlsd::net;

namespace {

nlohmann::json manifest() {
  std::ifstream f(dlsd::test::fixture("net/manifest.json"));
  return nlohmann::json::parse(f);
}

void expect_equal(const Weights& a, const Weights& b) {
  EXPECT_EQ(a.config, b.config);
  ASSERT_EQ(a.tensors.size(), b.tensors.size());
  for (size_t i = 0; i < a.tensors.size(); ++i) {
    EXPECT_EQ(a.tensors[i].name, b.tensors[i].name);
    EXPECT_EQ(a.tensors[i].shape, b.tensors[i].shape);
    EXPECT_EQ(a.tensors[i].data, b.tensors[i].data) << a.tensors[i].name;
  }
}

std::string message_of(const std::vector<uint8_t>& bytes) {
  try {
    parse_torch_checkpoint(bytes, "ckpt");
  } catch (const dlsd::Error& e) {
    EXPECT_EQ(e.kind(), dlsd::ErrorKind::Input) << e.what();
    return e.what();
  }
  return "";
}

}  // namespace

TEST(NetTorchCheckpoint, ConvertsExactly) {
  const nlohmann::json m = manifest();  // named: a range-for over a temporary's member would dangle
  ASSERT_EQ(m["checkpoints"].size(), 2u);
  for (const auto& c : m["checkpoints"]) {
    const std::string path = dlsd::test::fixture("net/" + c["file"].get<std::string>());
    CheckpointInfo info;
    const Weights w = load_torch_checkpoint(path, &info);
    NetConfig cfg;
    for (int i = 0; i < 4; ++i) cfg.widths[i] = c["widths"][i].get<int>();
    expect_equal(w, random_weights(cfg, c["seed"].get<uint64_t>(), InitKind::Fixture));
    EXPECT_EQ(info.skipped_num_batches_tracked, 20);
    EXPECT_EQ(info.stripped_module_prefix, !c["prefix"].get<std::string>().empty());
    EXPECT_TRUE(info.r_from_conf);
    EXPECT_EQ(info.top_level_keys, (std::vector<std::string>{"model", "optimizer", "lr_scheduler", "conf",
                                                             "epoch", "losses", "eval"}));
    EXPECT_FALSE(info.archive_prefix.empty());
    // convert -> .dlsd -> load gives the same weights (the convert-weights round trip).
    expect_equal(parse_weights(serialize_weights(w)), w);
    expect_equal(load_any_weights(path), w);
  }
}

TEST(NetTorchCheckpoint, LegacyFormatFp16) {
  const nlohmann::json m = manifest();
  const auto& c = m["legacy_checkpoint"];
  CheckpointInfo info;
  const Weights w = load_torch_checkpoint(dlsd::test::fixture("net/" + c["file"].get<std::string>()), &info);
  Weights want = random_weights(NetConfig{{1, 1, 1, 1}, 5}, c["seed"].get<uint64_t>(), InitKind::Fixture);
  round_to_fp16(want);
  expect_equal(w, want);
  EXPECT_EQ(info.skipped_num_batches_tracked, 20);
  EXPECT_TRUE(info.top_level_keys.empty());  // a bare state_dict
  EXPECT_FALSE(info.r_from_conf);
  const auto good = read_file_bytes(dlsd::test::fixture("net/" + c["file"].get<std::string>()));
  for (size_t n : {size_t(20), size_t(1000), good.size() - 1})
    EXPECT_FALSE(message_of({good.begin(), good.begin() + std::ptrdiff_t(n)}).empty()) << n;
  auto longer = good;
  longer.push_back(0);
  EXPECT_NE(message_of(longer).find("unexpected bytes"), std::string::npos);
  // Fuzz the legacy path (no CRC protects it).
  std::mt19937 rng(5);
  for (int it = 0; it < 500; ++it) {
    auto b = good;
    for (int k = 0; k < 1 + int(rng() % 4); ++k) b[rng() % b.size()] = uint8_t(rng());
    try {
      parse_torch_checkpoint(b, "fuzz");
    } catch (const dlsd::Error&) {
    }
  }
}

TEST(NetTorchCheckpoint, RejectsBadFiles) {
  const auto good = read_file_bytes(dlsd::test::fixture("net/ckpt_micro.tar"));
  EXPECT_NE(message_of({good.begin(), good.begin() + 100}).find("truncated"), std::string::npos);
  EXPECT_NE(message_of({good.begin(), good.end() - 30}).find("ckpt"), std::string::npos);
  EXPECT_NE(message_of(std::vector<uint8_t>(64, 0)).find("not a torch checkpoint"), std::string::npos);
  // A .dlsd file is not a checkpoint.
  const auto dlsd = serialize_weights(random_weights(NetConfig{{4, 8, 16, 32}, 5}, 1));
  EXPECT_NE(message_of(dlsd).find("not a torch checkpoint"), std::string::npos);
  // Corrupting one byte of a storage is caught by the ZIP CRC.
  auto bad = good;
  bad[good.size() / 2] ^= 1;
  EXPECT_FALSE(message_of(bad).empty());
  // load_any_weights reads .dlsd files too.
  EXPECT_EQ(load_any_weights(dlsd::test::fixture("net/micro_fp16.dlsd")).config.widths[3], 32);
}

TEST(NetTorchCheckpoint, FuzzOnlyThrowsDlsdErrors) {
  // Random truncations and byte flips must end in a dlsd::Error or a valid result, never a crash
  // (run under ASan/UBSan in the sanitizer preset). The CRC check catches most flips early, so
  // half of the mutations also patch the pickle-bearing region less aggressively by truncating.
  const auto good = read_file_bytes(dlsd::test::fixture("net/ckpt_module_prefix.tar"));
  std::mt19937 rng(42);
  int errors = 0;
  for (int it = 0; it < 300; ++it) {
    auto b = good;
    if (it % 2) {
      b.resize(rng() % b.size());
    } else {
      for (int k = 0; k < 1 + int(rng() % 8); ++k) b[rng() % b.size()] = uint8_t(rng());
    }
    try {
      parse_torch_checkpoint(b, "fuzz");
    } catch (const dlsd::Error&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 250);
}

TEST(NetTorchCheckpoint, FuzzUnpickler) {
  // Mutations of data.pkl itself (behind the ZIP CRC the test above mostly cannot reach it).
  const auto file = read_file_bytes(dlsd::test::fixture("net/ckpt_micro.tar"));
  std::vector<uint8_t> pkl;
  for (const auto& e : detail::read_zip(file, "ckpt"))
    if (e.name.ends_with("/data.pkl")) pkl.assign(e.data.begin(), e.data.end());
  ASSERT_GT(pkl.size(), 1000u);
  {
    const auto p = detail::unpickle(pkl, "pkl");
    ASSERT_EQ(p.root().type, detail::PyType::Dict);
    const auto* model = p.root().get("model");
    ASSERT_NE(model, nullptr);
    EXPECT_EQ(model->dict.size(), 144u);
    const auto* epoch = p.root().get("epoch");
    ASSERT_NE(epoch, nullptr);
    EXPECT_EQ(epoch->i, 3);
    const auto* train = p.root().get("conf")->get("train");
    EXPECT_EQ(train->get("big_int")->i, int64_t(1) << 40);
    EXPECT_EQ(train->get("neg")->i, -7);
    EXPECT_EQ(train->get("unicode")->s, "caf\xc3\xa9");
    EXPECT_EQ(p.root().get("lr_scheduler")->get("best")->f, INFINITY);
  }
  std::mt19937 rng(7);
  int errors = 0;
  for (int it = 0; it < 2000; ++it) {
    auto b = pkl;
    if (it % 3 == 0) {
      b.resize(rng() % b.size());
    } else {
      for (int k = 0; k < 1 + int(rng() % 4); ++k) b[rng() % b.size()] = uint8_t(rng());
    }
    try {
      (void)detail::unpickle(b, "fuzz");
    } catch (const dlsd::Error&) {
      ++errors;
    }
  }
  EXPECT_GT(errors, 600);
}
