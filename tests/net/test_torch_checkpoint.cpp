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

namespace {

// Hand-made protocol-2 pickles and stored ZIP archives, for hostile tensor metadata.
struct Pkl {
  std::vector<uint8_t> b;
  Pkl() { op(0x80).op(2); }  // PROTO 2
  Pkl& op(uint8_t o) {
    b.push_back(o);
    return *this;
  }
  Pkl& str(const std::string& s) {
    op('X');
    const uint32_t n = uint32_t(s.size());
    for (int k = 0; k < 4; ++k) b.push_back(uint8_t(n >> (8 * k)));
    b.insert(b.end(), s.begin(), s.end());
    return *this;
  }
  Pkl& num(int32_t v) {
    op('J');
    for (int k = 0; k < 4; ++k) b.push_back(uint8_t(uint32_t(v) >> (8 * k)));
    return *this;
  }
  Pkl& global(const std::string& m, const std::string& n) {
    op('c');
    const std::string s = m + "\n" + n + "\n";
    b.insert(b.end(), s.begin(), s.end());
    return *this;
  }
  Pkl& tuple(const std::vector<int32_t>& v) {
    op('(');
    for (int32_t x : v) num(x);
    return op('t');
  }
  // _rebuild_tensor_v2(('storage', torch.<type>, '0', 'cpu', numel), offset, sizes, strides, False, {})
  Pkl& tensor(const std::string& type, int32_t numel, int32_t offset, const std::vector<int32_t>& sizes,
              const std::vector<int32_t>& strides) {
    global("torch._utils", "_rebuild_tensor_v2").op('(').op('(').str("storage").global("torch", type);
    str("0").str("cpu").num(numel).op('t').op('Q').num(offset).tuple(sizes).tuple(strides);
    return op(0x89).op('}').op('t').op('R');
  }
};

void put32(std::vector<uint8_t>& b, uint32_t v) {
  for (int k = 0; k < 4; ++k) b.push_back(uint8_t(v >> (8 * k)));
}
void put16(std::vector<uint8_t>& b, uint16_t v) {
  b.push_back(uint8_t(v));
  b.push_back(uint8_t(v >> 8));
}

std::vector<uint8_t> make_zip(const std::vector<std::pair<std::string, std::vector<uint8_t>>>& files) {
  std::vector<uint8_t> z, cd;
  for (const auto& [name, data] : files) {
    const uint32_t off = uint32_t(z.size()), crc = crc32(data), n = uint32_t(data.size());
    for (auto* out : {&z, &cd}) {
      const bool central = out == &cd;
      put32(*out, central ? 0x02014b50 : 0x04034b50);
      if (central) put16(*out, 20);
      put16(*out, 20), put16(*out, 0), put16(*out, 0), put16(*out, 0), put16(*out, 0);
      put32(*out, crc), put32(*out, n), put32(*out, n);
      put16(*out, uint16_t(name.size())), put16(*out, 0);
      if (central) put16(*out, 0), put16(*out, 0), put16(*out, 0), put32(*out, 0), put32(*out, off);
      out->insert(out->end(), name.begin(), name.end());
      if (!central) out->insert(out->end(), data.begin(), data.end());
    }
  }
  const uint32_t cd_off = uint32_t(z.size());
  z.insert(z.end(), cd.begin(), cd.end());
  put32(z, 0x06054b50), put16(z, 0), put16(z, 0), put16(z, uint16_t(files.size())),
      put16(z, uint16_t(files.size()));
  put32(z, uint32_t(cd.size())), put32(z, cd_off), put16(z, 0);
  return z;
}

// {'model': {name: <value pickled by f>}} with storage data/0 of `storage_bytes` bytes.
template <class F>
std::vector<uint8_t> ckpt_with(const std::string& name, F&& value, size_t storage_bytes = 64) {
  Pkl p;
  p.op('}').op('(').str("model").op('}').op('(').str(name);
  value(p);
  p.op('u').op('u').op('.');
  return make_zip(
      {{"a/data.pkl", p.b}, {"a/data/0", std::vector<uint8_t>(storage_bytes, 0)}, {"a/version", {'3'}}});
}

}  // namespace

TEST(NetTorchCheckpoint, HostileTensorMetadata) {
  const std::string w0 = "backbone.block1.0.weight";
  auto msg = [](const std::vector<uint8_t>& b) { return message_of(b); };
  auto has = [](const std::string& m, const char* part) {
    return m.find(part) != std::string::npos ? ::testing::AssertionSuccess()
                                             : ::testing::AssertionFailure() << m;
  };
  // A well-formed tensor parses; the checkpoint then lacks the other layers.
  EXPECT_TRUE(has(msg(ckpt_with(w0,
                                [](Pkl& p) {
                                  p.tensor("FloatStorage", 16, 0, {4, 1, 2, 2}, {4, 4, 2, 1});
                                })),
                  "backbone.block2.0.weight' is absent"));
  EXPECT_TRUE(has(msg(ckpt_with(w0,
                                [](Pkl& p) {
                                  p.tensor("FloatStorage", 16, 0, {1 << 30, 1 << 30}, {0, 0});
                                })),
                  "absurdly large"));
  EXPECT_TRUE(
      has(msg(ckpt_with(w0, [](Pkl& p) { p.tensor("FloatStorage", 16, -1, {4}, {1}); })), "storage offset"));
  EXPECT_TRUE(has(msg(ckpt_with(w0,
                                [](Pkl& p) {
                                  p.tensor("FloatStorage", 16, 0, {4, 4}, {4, 2});
                                })),
                  "past the end of its storage"));
  EXPECT_TRUE(has(msg(ckpt_with(w0,
                                [](Pkl& p) {
                                  p.tensor("FloatStorage", 16, 0, {2, 1 << 30}, {1 << 30, 1 << 30});
                                })),
                  "past the end of its storage"));
  EXPECT_TRUE(has(msg(ckpt_with(w0, [](Pkl& p) { p.tensor("FloatStorage", 17, 0, {4}, {1}); })),
                  "fewer than its 17 elements"));
  EXPECT_TRUE(has(msg(ckpt_with(w0, [](Pkl& p) { p.tensor("LongStorage", 4, 0, {4}, {1}); })),
                  "storage type LongStorage"));
  EXPECT_TRUE(has(msg(ckpt_with(w0, [](Pkl& p) { p.num(3); })), "is a int, expected a tensor"));
  {
    Pkl p;
    p.op('}').op('(').str("epoch").num(3).op('u').op('.');
    EXPECT_TRUE(has(msg(make_zip({{"a/data.pkl", p.b}})), "no 'model' state_dict (top-level keys: epoch)"));
  }
  {
    Pkl p;
    p.op('}').op('(').str("model").op('}').op('(').str(w0);
    p.tensor("FloatStorage", 16, 0, {16}, {1});
    p.op('u').op('u').op('.');
    EXPECT_TRUE(has(msg(make_zip({{"a/data.pkl", p.b}})), "missing storage data/0"));
  }
  {  // unknown globals outside the state_dict are fine, inside they are not tensors
    Pkl p;
    p.op('}').op('(').str("model").op('}').op('(').str(w0).global("numpy", "dtype").op(')').op('R');
    p.op('u').op('u').op('.');
    EXPECT_TRUE(has(msg(make_zip({{"a/data.pkl", p.b}})), "is a object, expected a tensor"));
  }
}
