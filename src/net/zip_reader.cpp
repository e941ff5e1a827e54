// ZIP layout: APPNOTE.TXT (PKWARE) sections 4.3.7 (local header), 4.3.12 (central directory),
// 4.3.14-4.3.16 (ZIP64 end records and end of central directory).
#include "zip_reader.hpp"

#include <cstring>

#include "dlsd/error.hpp"
#include "dlsd/net/weights_io.hpp"

namespace dlsd::net::detail {

namespace {

constexpr uint32_t kLocalSig = 0x04034b50, kCentralSig = 0x02014b50, kEndSig = 0x06054b50;
constexpr uint32_t kZip64EndSig = 0x06064b50, kZip64LocatorSig = 0x07064b50;

struct Bytes {
  std::span<const uint8_t> b;
  const std::string& src;
  template <class T>
  T get(uint64_t off, const char* what) const {
    if (off > b.size() || b.size() - off < sizeof(T))
      fail(ErrorKind::Input, src + ": not a valid ZIP archive (" + what + " at offset " +
                                 std::to_string(off) + " lies past the end of the " +
                                 std::to_string(b.size()) + "-byte file)");
    T v;
    std::memcpy(&v, b.data() + off, sizeof(T));
    return v;
  }
};

}  // namespace

std::vector<ZipEntry> read_zip(std::span<const uint8_t> bytes, const std::string& src) {
  const Bytes r{bytes, src};
  if (bytes.size() < 22 || r.get<uint32_t>(0, "signature") != kLocalSig)
    fail(ErrorKind::Input,
         src +
             ": not a torch checkpoint (neither a torch.save ZIP archive nor torch's legacy pickle "
             "stream; the pre-0.4 tar format is not supported)");
  // End of central directory: the last 22 bytes unless there is an archive comment (<= 65535 bytes).
  uint64_t eocd = UINT64_MAX;
  const uint64_t lowest = bytes.size() >= 22 + 65535 ? bytes.size() - 22 - 65535 : 0;
  for (uint64_t p = bytes.size() - 22 + 1; p-- > lowest;)
    if (r.get<uint32_t>(p, "end record") == kEndSig) {
      eocd = p;
      break;
    }
  if (eocd == UINT64_MAX)
    fail(ErrorKind::Input, src + ": truncated ZIP archive (no end-of-central-directory record)");
  uint64_t count = r.get<uint16_t>(eocd + 10, "entry count");
  uint64_t cd_size = r.get<uint32_t>(eocd + 12, "directory size");
  uint64_t cd_off = r.get<uint32_t>(eocd + 16, "directory offset");
  if ((count == 0xFFFF || cd_size == 0xFFFFFFFF || cd_off == 0xFFFFFFFF) && eocd >= 20 &&
      r.get<uint32_t>(eocd - 20, "zip64 locator") == kZip64LocatorSig) {
    const uint64_t z = r.get<uint64_t>(eocd - 20 + 8, "zip64 end offset");
    if (r.get<uint32_t>(z, "zip64 end record") != kZip64EndSig)
      fail(ErrorKind::Input, src + ": malformed ZIP64 end record");
    count = r.get<uint64_t>(z + 32, "zip64 entry count");
    cd_size = r.get<uint64_t>(z + 40, "zip64 directory size");
    cd_off = r.get<uint64_t>(z + 48, "zip64 directory offset");
  }
  if (cd_off > bytes.size() || cd_size > bytes.size() - cd_off || count > cd_size / 46)
    fail(ErrorKind::Input, src + ": truncated or malformed ZIP central directory");
  std::vector<ZipEntry> out;
  uint64_t p = cd_off;
  for (uint64_t i = 0; i < count; ++i) {
    if (r.get<uint32_t>(p, "directory entry") != kCentralSig)
      fail(ErrorKind::Input, src + ": malformed ZIP central directory entry " + std::to_string(i));
    const uint16_t flags = r.get<uint16_t>(p + 8, "flags"), method = r.get<uint16_t>(p + 10, "method");
    const uint32_t crc = r.get<uint32_t>(p + 16, "crc");
    uint64_t csize = r.get<uint32_t>(p + 20, "size"), usize = r.get<uint32_t>(p + 24, "size");
    const uint16_t nlen = r.get<uint16_t>(p + 28, "name length"),
                   elen = r.get<uint16_t>(p + 30, "extra length"),
                   clen = r.get<uint16_t>(p + 32, "comment length");
    uint64_t loff = r.get<uint32_t>(p + 42, "local offset");
    if (p + 46 + nlen > bytes.size()) fail(ErrorKind::Input, src + ": truncated ZIP central directory");
    std::string name(reinterpret_cast<const char*>(bytes.data() + p + 46), nlen);
    // ZIP64 extended information (header id 1): the 0xFFFFFFFF fields, in order usize, csize, offset.
    for (uint64_t e = p + 46 + nlen, end = e + elen; e + 4 <= end;) {
      const uint16_t id = r.get<uint16_t>(e, "extra id"), sz = r.get<uint16_t>(e + 2, "extra size");
      if (id == 1) {
        uint64_t q = e + 4;
        if (usize == 0xFFFFFFFF) usize = r.get<uint64_t>(q, "zip64 size"), q += 8;
        if (csize == 0xFFFFFFFF) csize = r.get<uint64_t>(q, "zip64 size"), q += 8;
        if (loff == 0xFFFFFFFF) loff = r.get<uint64_t>(q, "zip64 offset");
      }
      e += 4 + uint64_t(sz);
    }
    if (method != 0)
      fail(ErrorKind::Input,
           src + ": ZIP entry '" + name + "' is compressed (method " + std::to_string(method) +
               "); torch.save writes stored entries, re-save the checkpoint with torch.save");
    if (flags & 1) fail(ErrorKind::Input, src + ": ZIP entry '" + name + "' is encrypted");
    if (csize != usize) fail(ErrorKind::Input, src + ": ZIP entry '" + name + "' has inconsistent sizes");
    if (r.get<uint32_t>(loff, "local header") != kLocalSig)
      fail(ErrorKind::Input,
           src + ": ZIP entry '" + name + "' has no local header at offset " + std::to_string(loff));
    const uint64_t data =
        loff + 30 + r.get<uint16_t>(loff + 26, "name length") + r.get<uint16_t>(loff + 28, "extra");
    if (data > bytes.size() || usize > bytes.size() - data)
      fail(ErrorKind::Input, src + ": truncated: ZIP entry '" + name + "' (" + std::to_string(usize) +
                                 " bytes) extends past the end of the file");
    ZipEntry z{std::move(name), bytes.subspan(data, usize)};
    if (crc32(z.data) != crc)
      fail(ErrorKind::Input, src + ": ZIP entry '" + z.name + "' is corrupted (CRC-32 mismatch)");
    out.push_back(std::move(z));
    p += 46 + uint64_t(nlen) + elen + clen;
  }
  return out;
}

}  // namespace dlsd::net::detail
