// Internals of the facade (not installed): the engine's weights behind dlsd::Model and the
// choice of network backend.
#pragma once

#include <memory>
#include <string>

#include "dlsd/detector/detector.hpp"
#include "dlsd/net/model.hpp"

namespace dlsd {

struct Model::Impl {
  std::string path;
  net::Weights weights;
};

// The network backend for a device string (see DetectorOptions::device; precision and
// tuning_cache only matter for Vulkan).
std::unique_ptr<net::Backend> make_backend(const net::Weights& weights, const std::string& device,
                                           int threads = 0, bool verbose = false,
                                           const std::string& precision = "auto",
                                           const std::string& tuning_cache = "");

}  // namespace dlsd
