// Per-device choice of the 3x3 conv shader of every layer shape (docs/vknet.md "Tuning"): the
// candidates are timed with GPU timestamps on the device, the fastest is kept, and the choices
// are cached on disk in one file per device and precision, keyed by the device, its driver
// version, the shaders' SPIR-V and the tile shapes. A file that is missing, unreadable, corrupt
// (syntax, checksum, a variant that cannot run the shape) or written for another key is ignored
// and rewritten; it is never trusted.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "dlsd/vknet/backend.hpp"
#include "ops.hpp"

namespace dlsd::vknet {

// A conv layer's shape as the shaders see it.
struct ConvShape {
  int cin = 0, cin4 = 0, cout4 = 0, w = 0, h = 0;
  bool operator==(const ConvShape&) const = default;
};

struct TuneEntry {
  ConvShape shape;
  ConvVariant variant = ConvVariant::Auto;
  std::vector<std::pair<ConvVariant, double>> ms;  // every candidate's best GPU time
};

// The variants a shape is timed with: the built-in choice (choose_conv) and the tiled GPU
// variants; only storage-buffer variants (`ssbo_ok`: an output plane pair fits a binding).
std::vector<ConvVariant> tune_candidates(const ConvShape& s, bool ssbo_ok);
// Whether `v` can run `s` (known, storage-buffer output, the one-channel variant on one channel).
bool variant_fits(ConvVariant v, const ConvShape& s);

// What a cache file must match: device name, vendor and device ids, driverVersion and
// driverInfo, API version, precision, the conv shaders' SPIR-V hash and the tile shapes.
std::string tuning_key(const rt::DeviceInfo& d, bool fp16);
// The cache file of a device and precision inside `dir`.
std::filesystem::path tuning_file(const std::filesystem::path& dir, const rt::DeviceInfo& d, bool fp16);

class TuningCache {
 public:
  // `file` empty: choices are kept in memory only.
  TuningCache(std::filesystem::path file, std::string key) : file_(std::move(file)), key_(std::move(key)) {}
  // Reads the file; false (table empty, `why` says why) when it is missing or not valid for the key.
  bool load(std::string* why = nullptr);
  const TuneEntry* find(const ConvShape& s) const;
  void put(TuneEntry e);
  // Writes the table (to a temporary file renamed over the old one). dlsd::Error(Input) when the
  // directory cannot be created or written.
  void save() const;
  const std::vector<TuneEntry>& entries() const { return entries_; }
  const std::filesystem::path& file() const { return file_; }

 private:
  std::filesystem::path file_;
  std::string key_;
  std::vector<TuneEntry> entries_;
};

// Times every candidate of the conv `p` from `in` to `out` (tensors of a planned pass: their
// contents are overwritten) and returns the entry with the fastest. GPU timestamps (wall clock
// where the queue has none), best of `repeats` after one warm-up run.
TuneEntry tune_conv(const rt::Context& ctx, const Kernels& k, const DevTensor& in, const DevTensor& out,
                    const ConvParams& p, int repeats);

}  // namespace dlsd::vknet
