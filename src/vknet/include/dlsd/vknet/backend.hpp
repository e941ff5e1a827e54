// The DeepLSD UNet on the Vulkan compute runtime (docs/vknet.md): a dlsd::net::Backend whose
// layers are the GLSL compute shaders of shaders/unet.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "dlsd/net/model.hpp"
#include "dlsd/runtime/context.hpp"
#include "dlsd/runtime/device.hpp"

namespace dlsd::vknet {

// Storage of activations and conv weights (accumulation is fp32 either way).
enum class Precision { Auto, Fp32, Fp16 };
const char* precision_name(Precision p);  // "auto", "fp32", "fp16"

// Per-device choice of the 3x3 conv shader of each layer shape (docs/vknet.md "Tuning").
//   Off     the built-in choice (measured on lavapipe).
//   Cached  the choices in the tuning cache; shapes it lacks are timed on the device (GPU
//           timestamps), and the cache is rewritten.
//   Retune  time every shape again (once per backend) and rewrite the cache (`deeplsd tune`).
//   Auto    Cached on GPUs; on CPU implementations (lavapipe) the cache when it covers a shape
//           (written by an explicit tune), else the built-in choice, never timing on its own.
enum class Tuning { Auto, Off, Cached, Retune };

struct VulkanOptions {
  // Device selector: "" = best (discrete > integrated > virtual > CPU), index or name substring.
  std::string device;
  // Print the chosen device (and a note when it is a CPU implementation) to stderr.
  bool verbose = false;
  // Validation layers (tests); messages go to `validation_log` when set.
  bool validation = false;
  bool sync_validation = false;  // and the layer's synchronization validation (missing barriers)
  std::shared_ptr<rt::ValidationLog> validation_log;
  // 3x3 conv shader for every layer: -1 = chosen per layer by shape (the default), else a
  // variant index as in LayerRunner::set_conv_variant (benchmarks compare them).
  int conv_variant = -1;
  // Caps the device heap the memory plan may use, in bytes (0 = the device's own): a small GPU
  // on any device, for tests of tiling.
  uint64_t heap_limit = 0;
  // Auto: fp16 on GPUs that offer 16-bit storage (rt::DeviceInfo::storage_16bit), fp32 on CPU
  // implementations such as lavapipe (where fp16 storage only adds conversions) and elsewhere.
  // Fp16 on a device without 16-bit storage is a dlsd::Error(Device). Error bound of fp16 against
  // fp32 on the shipped model: docs/vknet.md "fp16 storage".
  Precision precision = Precision::Auto;
  // Device buffers stay unmapped even on unified memory, so the input and output go through the
  // persistent staging buffers as on a discrete GPU (tests that path on lavapipe).
  bool force_staging = false;
  Tuning tuning = Tuning::Auto;
  // Directory of the tuning cache (one file per device and precision); "" = no file, tuned
  // choices live as long as the backend. The CLI passes $XDG_CACHE_HOME/deeplsd-vk (default
  // ~/.cache/deeplsd-vk); the library itself reads no environment variable.
  std::string tuning_cache;
};
// The precision `p` resolves to on `d` (Auto as above; Fp16 without support throws Device).
Precision resolve_precision(Precision p, const rt::DeviceInfo& d);

// Copies what it needs from `w` (validated: dlsd::Error(Input) on a malformed set) and creates
// the pipelines. Throws dlsd::Error(Device) when no device matches `options.device`.
std::unique_ptr<net::Backend> make_vulkan_backend(const net::Weights& w, const VulkanOptions& options);
std::unique_ptr<net::Backend> make_vulkan_backend(const net::Weights& w, const std::string& device = "",
                                                  bool verbose = false);

// Lines describing the tuning cache of `d` in `cache_dir` (both precisions): the file and whether
// it is valid for this device, driver and shader build, then each layer shape's choice and the
// candidates' times (`deeplsd devices --verbose`).
std::vector<std::string> describe_tuning(const std::string& cache_dir, const rt::DeviceInfo& d);

// True when a Vulkan device other than a CPU implementation (lavapipe) offers compute.
bool has_gpu_device();

// Device memory of one forward pass at W x H, planned without a device: the activation arena
// (after reuse), the same activations without reuse, the packed weights and the input/output
// buffers, in bytes.
struct MemoryReport {
  uint64_t activations = 0;
  uint64_t activations_no_reuse = 0;
  uint64_t weights = 0;
  uint64_t io = 0;
  uint64_t total() const { return activations + weights + io; }
};
MemoryReport plan_memory(const net::NetConfig& config, int width, int height);

// FLOPs (2 per multiply-add) of every convolution dispatch of a forward pass at W x H, labelled
// like Backend::last_timings() (e.g. "backbone.block1.0"); the heads' 1x1 convs are under
// "heads.1x1+transforms". Their sum at 512 x 512 with full widths is 353.1 GFLOP (facts 1.7).
std::vector<std::pair<std::string, double>> layer_flops(const net::NetConfig& config, int width, int height);

}  // namespace dlsd::vknet
