// The project's weight file format (.dlsd), specified in docs/net.md "Weight file format":
// a 64-byte header (magic "DLSDNET\0", version, dtype, widths, r, tensor count, file size, data
// offset), a tensor table (name, shape, data offset), 64-byte aligned tensor data in fp32 or fp16
// little-endian, and a trailing CRC-32 (IEEE 802.3 / zlib) of everything before it.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "dlsd/net/model.hpp"

namespace dlsd::net {

enum class WeightDtype : uint32_t { F32 = 1, F16 = 2 };

inline constexpr char kWeightMagic[8] = {'D', 'L', 'S', 'D', 'N', 'E', 'T', '\0'};
inline constexpr uint32_t kWeightVersion = 1;

// Encodes / decodes weights. serialize validates `w` first (validate_weights) and, for F16, throws
// dlsd::Error(Usage) when a value lies outside the fp16 range (|x| > 65504).
std::vector<uint8_t> serialize_weights(const Weights& w, WeightDtype dtype = WeightDtype::F32);
// Decodes and fully validates: wrong magic/version/dtype, truncation, trailing bytes, a bad
// checksum, a malformed table, names/shapes that differ from expected_tensors(config), NaN/Inf or
// negative running_var are dlsd::Error(Input) whose message starts with `source`.
// Never reads outside `bytes` (fuzz-safe). `dtype_out`, when given, receives the stored dtype.
Weights parse_weights(std::span<const uint8_t> bytes, const std::string& source = "weights",
                      WeightDtype* dtype_out = nullptr);

// File versions. save_weights refuses to replace an existing file unless overwrite is true
// (dlsd::Error(Usage)); it writes to `path + ".tmp"` and renames, so a crash leaves no partial file.
Weights load_weights(const std::string& path, WeightDtype* dtype_out = nullptr);
void save_weights(const std::string& path, const Weights& w, WeightDtype dtype = WeightDtype::F32,
                  bool overwrite = false);

// IEEE 754 binary16 conversion: round to nearest even; overflow gives +-inf, NaN stays NaN.
uint16_t float_to_half(float f);
float half_to_float(uint16_t h);
// Rounds every value of `w` through fp16 (what an F16 file stores), in place.
void round_to_fp16(Weights& w);

// CRC-32 (polynomial 0xEDB88320 reflected, init and final xor 0xFFFFFFFF), as zlib.crc32.
uint32_t crc32(std::span<const uint8_t> bytes, uint32_t crc = 0);

// Whole file into memory; dlsd::Error(Input) naming the path when it cannot be read.
std::vector<uint8_t> read_file_bytes(const std::string& path);

}  // namespace dlsd::net
