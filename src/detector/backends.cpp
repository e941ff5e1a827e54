// Backend selection and the default model location.
#include "backends.hpp"

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>

#include "dlsd/cpu/backend.hpp"
#include "dlsd/error.hpp"
#include "dlsd/log.hpp"
#include "dlsd/net/reference.hpp"
#include "dlsd/vknet/backend.hpp"

namespace fs = std::filesystem;

namespace dlsd {
namespace {

constexpr const char* kModelFile = "share/deeplsd-vk/deeplsd.dlsd";

// The folder of the binary this code was linked into: the executable, libdeeplsd-vk.so or the
// Python extension (dladdr of a function of this file), so that the lookup follows the library
// wherever it is installed.
fs::path library_dir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<const void*>(&library_dir), &info) == 0 || !info.dli_fname) return {};
  std::error_code ec;
  const fs::path self = fs::canonical(info.dli_fname, ec);
  return ec ? fs::path() : self.parent_path();
}

std::unique_ptr<net::Backend> cpu_backend(const net::Weights& w, int threads) {
  cpu::CpuOptions o;
  o.threads = threads;
  return cpu::make_cpu_backend(w, o);
}

}  // namespace

std::string default_model_path() {
  if (const char* env = std::getenv("DLSD_MODEL"); env && *env) {
    if (!fs::is_regular_file(env))
      fail(ErrorKind::Input, std::string("DLSD_MODEL=") + env + ": no such file");
    return env;
  }
  std::vector<fs::path> candidates;
  if (const fs::path dir = library_dir(); !dir.empty()) {
    candidates.push_back(dir.parent_path() / kModelFile);  // installed: bin/ or lib/ -> share/
    candidates.push_back(dir / kModelFile);                // build tree: build/deeplsd -> build/share/
  }
  for (const auto& c : candidates)
    if (fs::is_regular_file(c)) return c.string();
  std::string msg = "no default model found (tried";
  for (const auto& c : candidates) msg.append(" ").append(c.string());
  msg.append("); pass a weights file or set DLSD_MODEL");
  fail(ErrorKind::Input, msg);
}

std::unique_ptr<net::Backend> make_backend(const net::Weights& w, const std::string& device, int threads,
                                           bool verbose, const std::string& precision,
                                           const std::string& tuning_cache) {
  if (device == "reference") return net::make_reference_backend(w);
  if (device == "cpu") return cpu_backend(w, threads);
  const bool vulkan = device == "vulkan" || device.rfind("vulkan:", 0) == 0;
  if (!vulkan && device != "auto")
    fail(ErrorKind::Usage,
         "unknown device '" + device + "' (use auto, cpu, reference, vulkan or vulkan:<index|name>)");
  vknet::VulkanOptions vo;
  vo.device = device.rfind("vulkan:", 0) == 0 ? device.substr(7) : "";
  vo.verbose = verbose;
  vo.precision = precision == "fp16"   ? vknet::Precision::Fp16
                 : precision == "fp32" ? vknet::Precision::Fp32
                                       : vknet::Precision::Auto;
  vo.tuning_cache = tuning_cache;
  if (vulkan) return vknet::make_vulkan_backend(w, vo);
  // auto: a real GPU if there is one; on a CPU-only Vulkan (lavapipe) the native CPU engine is
  // several times faster (docs/detect.md), so use it instead and say so.
  if (vknet::has_gpu_device()) return vknet::make_vulkan_backend(w, vo);
  if (verbose)
    log_message(LogLevel::Info, "deeplsd: no Vulkan GPU found; using the CPU engine (lavapipe is slower)");
  return cpu_backend(w, threads);
}

}  // namespace dlsd
