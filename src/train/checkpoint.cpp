#include "checkpoint.hpp"

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "dlsd/error.hpp"
#include "dlsd/net/weights_io.hpp"

namespace fs = std::filesystem;

namespace dlsd::train {
namespace {

constexpr char kAdamMagic[8] = {'D', 'L', 'S', 'D', 'A', 'D', 'A', 'M'};

void write_vec(std::ofstream& f, const std::vector<float>& v) {
  const uint64_t n = v.size();
  f.write(reinterpret_cast<const char*>(&n), sizeof n);
  f.write(reinterpret_cast<const char*>(v.data()), std::streamsize(n * sizeof(float)));
}

std::vector<float> read_vec(std::ifstream& f, const std::string& path) {
  uint64_t n = 0;
  if (!f.read(reinterpret_cast<char*>(&n), sizeof n) || n > (uint64_t(1) << 32))
    fail(ErrorKind::Input, path + ": truncated or corrupt optimizer state");
  std::vector<float> v(n);
  if (!f.read(reinterpret_cast<char*>(v.data()), std::streamsize(n * sizeof(float))))
    fail(ErrorKind::Input, path + ": truncated optimizer state");
  return v;
}

void save_adam(const std::string& path, const cpu::AdamState& a) {
  std::ofstream f(path, std::ios::binary);
  f.write(kAdamMagic, 8);
  const int64_t step = a.step;
  const uint64_t n = a.m.size();
  f.write(reinterpret_cast<const char*>(&step), sizeof step);
  f.write(reinterpret_cast<const char*>(&n), sizeof n);
  for (std::size_t i = 0; i < n; ++i) {
    write_vec(f, a.m[i]);
    write_vec(f, a.v[i]);
  }
  if (!f) fail(ErrorKind::Input, "cannot write " + path);
}

cpu::AdamState load_adam(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char magic[8];
  if (!f.read(magic, 8) || std::string(magic, 8) != std::string(kAdamMagic, 8))
    fail(ErrorKind::Input, path + ": not an optimizer state file");
  cpu::AdamState a;
  uint64_t n = 0;
  if (!f.read(reinterpret_cast<char*>(&a.step), sizeof a.step) || !f.read(reinterpret_cast<char*>(&n), sizeof n) ||
      n > 10000)
    fail(ErrorKind::Input, path + ": corrupt optimizer state header");
  for (uint64_t i = 0; i < n; ++i) {
    a.m.push_back(read_vec(f, path));
    a.v.push_back(read_vec(f, path));
  }
  return a;
}

}  // namespace

void save_checkpoint(const std::string& dir, const cpu::Trainer& t, const LoopState& s) {
  const fs::path tmp = dir + ".tmp";
  fs::remove_all(tmp);
  fs::create_directories(tmp);
  net::save_weights((tmp / "weights.dlsd").string(), t.weights(), net::WeightDtype::F32, true);
  save_adam((tmp / "adam.bin").string(), t.adam_state());
  nlohmann::json j{{"step", s.step},           {"lr", s.lr},           {"best_val", s.best_val},
                   {"bad_validations", s.bad_validations}, {"elapsed_s", s.elapsed_s}, {"rng", s.rng}};
  std::ofstream(tmp / "state.json") << j.dump(1) << "\n";
  const fs::path old = dir + ".old";
  fs::remove_all(old);
  if (fs::exists(dir)) fs::rename(dir, old);
  fs::rename(tmp, dir);
  fs::remove_all(old);
}

LoopState load_checkpoint(const std::string& dir, cpu::Trainer& t) {
  if (!fs::is_directory(dir)) fail(ErrorKind::Input, "no checkpoint to resume at '" + dir + "'");
  t.set_weights(net::load_weights((fs::path(dir) / "weights.dlsd").string()));
  t.set_adam_state(load_adam((fs::path(dir) / "adam.bin").string()));
  std::ifstream f(fs::path(dir) / "state.json");
  LoopState s;
  try {
    const auto j = nlohmann::json::parse(f);
    s.step = j.at("step").get<int64_t>();
    s.lr = j.at("lr").get<double>();
    s.best_val = j.at("best_val").get<double>();
    s.bad_validations = j.at("bad_validations").get<int>();
    s.elapsed_s = j.at("elapsed_s").get<double>();
    s.rng = j.at("rng").get<std::string>();
  } catch (const std::exception& e) {
    fail(ErrorKind::Input, dir + "/state.json: " + e.what());
  }
  t.set_learning_rate(s.lr);
  return s;
}

}  // namespace dlsd::train
