// .dlsd weight files (format: docs/net.md "Weight file format").
#include "dlsd/net/weights_io.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "dlsd/error.hpp"
#include "dlsd/net/architecture.hpp"

namespace dlsd::net {

static_assert(std::endian::native == std::endian::little, "the .dlsd reader assumes a little-endian host");

namespace {

constexpr size_t kHeaderSize = 64;
constexpr size_t kAlign = 64;
constexpr int kMaxDims = 8;

std::array<uint32_t, 256> make_crc_table() {
  std::array<uint32_t, 256> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}

// Little-endian writer.
struct Writer {
  std::vector<uint8_t> b;
  template <class T>
  void put(T v) {
    uint8_t tmp[sizeof(T)];
    std::memcpy(tmp, &v, sizeof(T));
    b.insert(b.end(), tmp, tmp + sizeof(T));
  }
  template <class T>
  void put_at(size_t off, T v) {
    std::memcpy(b.data() + off, &v, sizeof(T));
  }
  void pad_to(size_t align) {
    while (b.size() % align) b.push_back(0);
  }
};

// Bounds-checked little-endian reader; every overrun is a clear Input error.
struct Reader {
  std::span<const uint8_t> b;
  size_t pos = 0;
  const std::string& src;
  template <class T>
  T get(const char* what) {
    if (pos > b.size() || b.size() - pos < sizeof(T))
      fail(ErrorKind::Input, src + ": malformed tensor table (reading " + what + " past the table end)");
    T v;
    std::memcpy(&v, b.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
};

}  // namespace

uint32_t crc32(std::span<const uint8_t> bytes, uint32_t crc) {
  static const std::array<uint32_t, 256> table = make_crc_table();  // immutable after init
  crc = ~crc;
  for (uint8_t x : bytes) crc = table[(crc ^ x) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

uint16_t float_to_half(float f) {
  const uint32_t x = std::bit_cast<uint32_t>(f);
  const uint16_t sign = uint16_t((x >> 16) & 0x8000);
  const uint32_t exp = (x >> 23) & 0xFF;
  uint32_t mant = x & 0x7FFFFF;
  if (exp == 0xFF) return uint16_t(sign | 0x7C00 | (mant ? 0x200 : 0));  // inf / NaN
  const int e = int(exp) - 127 + 15;
  if (e >= 31) return uint16_t(sign | 0x7C00);  // overflow
  if (e <= 0) {
    // Subnormal half (or zero): shift the full mantissa, round to nearest even.
    if (e < -10) return sign;
    mant |= 0x800000;
    const int shift = 14 - e;
    uint32_t h = mant >> shift;
    const uint32_t rem = mant & ((1u << shift) - 1), half = 1u << (shift - 1);
    if (rem > half || (rem == half && (h & 1))) ++h;
    return uint16_t(sign | h);
  }
  uint32_t h = (uint32_t(e) << 10) | (mant >> 13);
  const uint32_t rem = mant & 0x1FFF;
  if (rem > 0x1000 || (rem == 0x1000 && (h & 1))) ++h;  // may carry into the exponent: correct
  return uint16_t(sign | h);
}

float half_to_float(uint16_t h) {
  const uint32_t sign = uint32_t(h & 0x8000) << 16;
  const uint32_t exp = (h >> 10) & 0x1F, mant = h & 0x3FF;
  if (exp == 0) {
    const float v = std::ldexp(float(mant), -24);
    return sign ? -v : v;
  }
  if (exp == 31) return std::bit_cast<float>(sign | 0x7F800000u | (mant << 13));
  return std::bit_cast<float>(sign | ((exp + 112) << 23) | (mant << 13));
}

void round_to_fp16(Weights& w) {
  for (auto& t : w.tensors)
    for (auto& v : t.data) v = half_to_float(float_to_half(v));
}

std::vector<uint8_t> serialize_weights(const Weights& w, WeightDtype dtype) {
  validate_weights(w, "serialize_weights");
  if (w.config.widths.size() != 4 || w.config.head_width != kHeadWidth)
    fail(ErrorKind::Usage, "serialize_weights: the .dlsd format stores a UNet of depth 4 with heads " +
                               std::to_string(kHeadWidth) + " wide, not " +
                               std::to_string(w.config.widths.size()) + " levels and heads " +
                               std::to_string(w.config.head_width) + " wide");
  if (dtype != WeightDtype::F32 && dtype != WeightDtype::F16)
    fail(ErrorKind::Usage, "serialize_weights: unknown dtype " + std::to_string(uint32_t(dtype)));
  Writer wr;
  wr.b.insert(wr.b.end(), kWeightMagic, kWeightMagic + 8);
  wr.put<uint32_t>(kWeightVersion);
  wr.put<uint32_t>(uint32_t(dtype));
  for (int s : w.config.widths) wr.put<int32_t>(s);
  wr.put<float>(w.config.r);
  wr.put<uint32_t>(uint32_t(w.tensors.size()));
  wr.put<uint64_t>(0);                  // file size, patched below
  wr.put<uint64_t>(0);                  // data offset, patched below
  wr.put<uint32_t>(uint32_t(w.frame));  // offset 56: the training frame (0 in files made before it)
  wr.pad_to(kHeaderSize);
  const size_t esize = dtype == WeightDtype::F32 ? 4 : 2;
  uint64_t off = 0;
  for (const auto& t : w.tensors) {
    wr.put<uint16_t>(uint16_t(t.name.size()));
    wr.b.insert(wr.b.end(), t.name.begin(), t.name.end());
    wr.put<uint8_t>(uint8_t(t.shape.size()));
    for (auto d : t.shape) wr.put<int64_t>(d);
    wr.put<uint64_t>(off);
    off += (uint64_t(t.numel()) * esize + kAlign - 1) / kAlign * kAlign;
  }
  wr.pad_to(kAlign);
  const size_t data_offset = wr.b.size();
  for (const auto& t : w.tensors) {
    for (size_t i = 0; i < t.data.size(); ++i) {
      if (dtype == WeightDtype::F32) {
        wr.put<float>(t.data[i]);
      } else {
        if (std::fabs(t.data[i]) > 65504.0f)
          fail(ErrorKind::Usage, "serialize_weights: tensor '" + t.name + "' element " + std::to_string(i) +
                                     " = " + std::to_string(t.data[i]) + " is outside the fp16 range");
        wr.put<uint16_t>(float_to_half(t.data[i]));
      }
    }
    wr.pad_to(kAlign);
  }
  wr.put_at<uint64_t>(40, uint64_t(wr.b.size() + 4));
  wr.put_at<uint64_t>(48, uint64_t(data_offset));
  wr.put<uint32_t>(crc32(wr.b));
  return wr.b;
}

Weights parse_weights(std::span<const uint8_t> bytes, const std::string& src, WeightDtype* dtype_out) {
  if (bytes.size() < 8 || std::memcmp(bytes.data(), kWeightMagic, 8) != 0)
    fail(ErrorKind::Input, src +
                               ": not a DeepLSD-VK weight file (wrong magic; expected \"DLSDNET\\0\"; "
                               "convert PyTorch checkpoints with `deeplsd convert-weights`)");
  if (bytes.size() < kHeaderSize + 4)
    fail(ErrorKind::Input, src + ": truncated (" + std::to_string(bytes.size()) + " bytes, header needs " +
                               std::to_string(kHeaderSize + 4) + ")");
  auto rd = [&](size_t off, auto v) {
    std::memcpy(&v, bytes.data() + off, sizeof(v));
    return v;
  };
  const uint32_t version = rd(8, uint32_t{});
  if (version != kWeightVersion)
    fail(ErrorKind::Input, src + ": unsupported format version " + std::to_string(version) +
                               " (this build reads version " + std::to_string(kWeightVersion) + ")");
  const uint64_t file_size = rd(40, uint64_t{});
  if (bytes.size() < file_size)
    fail(ErrorKind::Input, src + ": truncated (" + std::to_string(bytes.size()) + " bytes, header says " +
                               std::to_string(file_size) + ")");
  if (bytes.size() > file_size)
    fail(ErrorKind::Input, src + ": " + std::to_string(bytes.size() - file_size) +
                               " unexpected bytes after the end the header gives (" +
                               std::to_string(file_size) + ")");
  const uint32_t stored_crc = rd(file_size - 4, uint32_t{});
  const uint32_t crc = crc32(bytes.first(file_size - 4));
  if (crc != stored_crc)
    fail(ErrorKind::Input, src + ": checksum mismatch (file is corrupted: stored CRC-32 " +
                               std::to_string(stored_crc) + ", computed " + std::to_string(crc) + ")");
  const uint32_t dt = rd(12, uint32_t{});
  if (dt != uint32_t(WeightDtype::F32) && dt != uint32_t(WeightDtype::F16))
    fail(ErrorKind::Input, src + ": unknown dtype code " + std::to_string(dt) + " (1 = fp32, 2 = fp16)");
  const WeightDtype dtype = WeightDtype(dt);
  Weights w;
  for (size_t i = 0; i < 4; ++i) w.config.widths[i] = rd(16 + 4 * i, int32_t{});
  w.config.r = rd(32, float{});
  try {
    validate_config(w.config);
  } catch (const Error& e) {
    fail(ErrorKind::Input, src + ": " + e.what());
  }
  const uint32_t frame = rd(56, uint32_t{});
  if (frame > uint32_t(LineFrame::Pytlsd))
    fail(ErrorKind::Input,
         src + ": unknown training frame code " + std::to_string(frame) + " (0 = pixel centre, 1 = pytlsd)");
  w.frame = LineFrame(frame);
  const uint32_t count = rd(36, uint32_t{});
  const uint64_t data_offset = rd(48, uint64_t{});
  if (data_offset < kHeaderSize || data_offset > file_size - 4)
    fail(ErrorKind::Input, src + ": data offset " + std::to_string(data_offset) + " outside the file");
  const size_t expected_count = expected_tensors(w.config).size();
  if (count != expected_count)
    fail(ErrorKind::Input,
         src + ": holds " + std::to_string(count) + " tensors, expected " + std::to_string(expected_count));
  Reader r{bytes.first(data_offset), kHeaderSize, src};
  const size_t esize = dtype == WeightDtype::F32 ? 4 : 2;
  const uint64_t data_size = file_size - 4 - data_offset;
  for (uint32_t i = 0; i < count; ++i) {
    Tensor t;
    const uint16_t len = r.get<uint16_t>("a name length");
    if (len > data_offset - r.pos)
      fail(ErrorKind::Input, src + ": malformed tensor table (name past the end)");
    t.name.assign(reinterpret_cast<const char*>(bytes.data() + r.pos), len);
    r.pos += len;
    const uint8_t nd = r.get<uint8_t>("a rank");
    if (nd > kMaxDims)
      fail(ErrorKind::Input, src + ": tensor '" + t.name + "' has rank " + std::to_string(nd));
    int64_t numel = 1;
    for (int d = 0; d < nd; ++d) {
      const int64_t dim = r.get<int64_t>("a dimension");
      if (dim < 0 || dim > (int64_t(1) << 32))
        fail(ErrorKind::Input, src + ": tensor '" + t.name + "' has dimension " + std::to_string(dim));
      t.shape.push_back(dim);
      if (dim > 0 && numel > (int64_t(1) << 34) / dim)  // checked before multiplying: no overflow
        fail(ErrorKind::Input, src + ": tensor '" + t.name + "' is absurdly large");
      numel *= dim;
    }
    const uint64_t off = r.get<uint64_t>("a data offset");
    const uint64_t nbytes = uint64_t(numel) * esize;
    if (off > data_size || nbytes > data_size - off)
      fail(ErrorKind::Input, src + ": tensor '" + t.name + "' data lies outside the file");
    t.data.resize(size_t(numel));
    const uint8_t* p = bytes.data() + data_offset + off;
    if (dtype == WeightDtype::F32) {
      std::memcpy(t.data.data(), p, nbytes);
    } else {
      for (int64_t k = 0; k < numel; ++k) {
        uint16_t h;
        std::memcpy(&h, p + 2 * k, 2);
        t.data[size_t(k)] = half_to_float(h);
      }
    }
    w.tensors.push_back(std::move(t));
  }
  validate_weights(w, src);
  if (dtype_out) *dtype_out = dtype;
  return w;
}

std::vector<uint8_t> read_file_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) fail(ErrorKind::Input, path + ": cannot open for reading");
  f.seekg(0, std::ios::end);
  const std::streamoff n = f.tellg();
  if (n < 0) fail(ErrorKind::Input, path + ": cannot determine the file size");
  f.seekg(0);
  std::vector<uint8_t> b(static_cast<size_t>(n));
  if (n > 0 && !f.read(reinterpret_cast<char*>(b.data()), n)) fail(ErrorKind::Input, path + ": read error");
  return b;
}

Weights load_weights(const std::string& path, WeightDtype* dtype_out) {
  const auto bytes = read_file_bytes(path);
  return parse_weights(bytes, path, dtype_out);
}

void save_weights(const std::string& path, const Weights& w, WeightDtype dtype, bool overwrite) {
  namespace fs = std::filesystem;
  if (!overwrite && fs::exists(path)) fail(ErrorKind::Usage, path + ": exists and overwrite is off");
  const auto bytes = serialize_weights(w, dtype);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) fail(ErrorKind::Input, tmp + ": cannot open for writing");
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    if (!f) fail(ErrorKind::Input, tmp + ": write error");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) fail(ErrorKind::Input, path + ": cannot rename from " + tmp + ": " + ec.message());
}

}  // namespace dlsd::net
