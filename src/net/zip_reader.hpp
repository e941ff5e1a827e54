// Minimal read-only ZIP parser for torch.save archives (internal to dlsd_net).
// Supports stored (uncompressed) entries, which is all torch.save writes, and ZIP64 records.
// Never reads outside the given bytes; every problem is a dlsd::Error(Input) starting with `source`.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace dlsd::net::detail {

struct ZipEntry {
  std::string name;
  std::span<const uint8_t> data;  // a view into the archive bytes
};

// Parses the central directory, checks every entry (stored, in bounds, CRC-32 matches).
std::vector<ZipEntry> read_zip(std::span<const uint8_t> bytes, const std::string& source);

}  // namespace dlsd::net::detail
