#include "vulkan_options.hpp"

#include <cstdlib>

namespace dlsd::cli {

void add_precision_option(CLI::App& app, std::string& precision) {
  app.add_option("--precision", precision,
                 "Vulkan storage of activations and weights: auto (fp16 on GPUs with 16-bit storage, fp32 "
                 "on CPU implementations such as lavapipe), fp32 or fp16; arithmetic is fp32")
      ->check(CLI::IsMember({"auto", "fp32", "fp16"}))
      ->capture_default_str();
}

std::string tuning_cache_dir() {
  // The XDG base directory specification: $XDG_CACHE_HOME if set and absolute, else ~/.cache.
  if (const char* x = std::getenv("XDG_CACHE_HOME"); x && x[0] == '/') return std::string(x) + "/deeplsd-vk";
  if (const char* h = std::getenv("HOME"); h && h[0]) return std::string(h) + "/.cache/deeplsd-vk";
  return {};
}

}  // namespace dlsd::cli
