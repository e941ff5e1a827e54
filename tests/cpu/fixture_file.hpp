// Reader of the DLSDFIX1 tensor files written by tools/make_cpu_fixtures.py.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "dlsd/net/model.hpp"

namespace dlsd::cpu::test {

struct FixtureTensor {
  std::vector<int64_t> shape;
  std::vector<float> data;
};

// name -> tensor; throws std::runtime_error on a malformed file.
std::map<std::string, FixtureTensor> read_fixture(const std::string& path);

// The tensors named "<prefix><state_dict name>" as a net::Weights (in file order).
net::Weights weights_with_prefix(const std::map<std::string, FixtureTensor>& fx,
                                 const std::vector<std::string>& order, const std::string& prefix);

// Names in file order (read_fixture's map loses it).
std::vector<std::string> fixture_order(const std::string& path);

}  // namespace dlsd::cpu::test
