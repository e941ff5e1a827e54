#include "fixture_file.hpp"

#include <cstring>
#include <fstream>
#include <stdexcept>

namespace dlsd::cpu::test {

namespace {

template <class T>
T get(std::ifstream& f) {
  T v{};
  f.read(reinterpret_cast<char*>(&v), sizeof(T));
  if (!f) throw std::runtime_error("fixture truncated");
  return v;
}

std::vector<std::pair<std::string, FixtureTensor>> read_all(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open fixture " + path);
  char magic[8];
  f.read(magic, 8);
  if (!f || std::memcmp(magic, "DLSDFIX1", 8) != 0) throw std::runtime_error("bad magic in " + path);
  const auto count = get<uint32_t>(f);
  std::vector<std::pair<std::string, FixtureTensor>> out;
  for (uint32_t i = 0; i < count; ++i) {
    const auto len = get<uint32_t>(f);
    std::string name(len, '\0');
    f.read(name.data(), len);
    FixtureTensor t;
    const auto nd = get<uint32_t>(f);
    int64_t n = 1;
    for (uint32_t d = 0; d < nd; ++d) {
      t.shape.push_back(get<int64_t>(f));
      n *= t.shape.back();
    }
    t.data.resize(std::size_t(n));
    f.read(reinterpret_cast<char*>(t.data.data()), std::streamsize(n * 4));
    if (!f) throw std::runtime_error("fixture truncated at " + name);
    out.emplace_back(std::move(name), std::move(t));
  }
  return out;
}

}  // namespace

std::map<std::string, FixtureTensor> read_fixture(const std::string& path) {
  std::map<std::string, FixtureTensor> m;
  for (auto& [k, v] : read_all(path)) m[k] = std::move(v);
  return m;
}

std::vector<std::string> fixture_order(const std::string& path) {
  std::vector<std::string> names;
  for (auto& kv : read_all(path)) names.push_back(kv.first);
  return names;
}

net::Weights weights_with_prefix(const std::map<std::string, FixtureTensor>& fx,
                                 const std::vector<std::string>& order, const std::string& prefix) {
  net::Weights w;
  const auto& widths = fx.at("cfg/widths").data;
  for (int i = 0; i < 4; ++i) w.config.widths[std::size_t(i)] = int(widths[std::size_t(i)]);
  w.config.r = fx.at("cfg/r").data[0];
  for (const auto& name : order) {
    if (name.rfind(prefix, 0) != 0) continue;
    const auto& t = fx.at(name);
    w.tensors.push_back({name.substr(prefix.size()), t.shape, t.data});
  }
  // The fixture's heads are 8 wide inside (tools/make_cpu_fixtures.py).
  if (const net::Tensor* h = w.find("df_head.0.weight")) w.config.head_width = int(h->shape[0]);
  return w;
}

}  // namespace dlsd::cpu::test
