#include "dlsd/io/pfm.hpp"

#include <cstdio>
#include <cctype>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>
#include <vector>

#include "dlsd/error.hpp"

namespace dlsd::io {
namespace {

std::vector<char> read_all(const std::string& path) {
  const bool gz = path.size() > 3 && path.compare(path.size() - 3, 3, ".gz") == 0;
  if (!gz) {
    std::ifstream f(path, std::ios::binary);
    if (!f) fail(ErrorKind::Input, "cannot open " + path);
    return {std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>()};
  }
  // gzip: decompress with the system's gzip to keep zlib out of the dependency list.
  std::string cmd = "gzip -dc '" + path + "'";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) fail(ErrorKind::Input, "cannot run gzip for " + path);
  std::vector<char> buf;
  char chunk[1 << 16];
  std::size_t n;
  while ((n = fread(chunk, 1, sizeof chunk, p)) > 0) buf.insert(buf.end(), chunk, chunk + n);
  if (pclose(p) != 0 || buf.empty()) fail(ErrorKind::Input, "cannot decompress " + path);
  return buf;
}

}  // namespace

void write_pfm(const std::string& path, ImageView<const float> img) {
  std::ofstream f(path, std::ios::binary);
  if (!f) fail(ErrorKind::Input, "cannot write " + path);
  f << "Pf\n" << img.width << " " << img.height << "\n-1.0\n";
  for (int y = img.height - 1; y >= 0; --y)
    f.write(reinterpret_cast<const char*>(img.row(y)), std::streamsize(sizeof(float)) * img.width);
  if (!f) fail(ErrorKind::Input, "write failed: " + path);
}

Image<float> read_pfm(const std::string& path) {
  const std::vector<char> buf = read_all(path);
  return decode_pfm(buf.data(), buf.size(), path);
}

Image<float> decode_pfm(const char* data, std::size_t size, const std::string& path) {
  const std::string_view buf(data, size);
  std::size_t pos = 0;
  auto token = [&]() {
    while (pos < buf.size() && std::isspace(static_cast<unsigned char>(buf[pos]))) ++pos;
    std::string t;
    while (pos < buf.size() && !std::isspace(static_cast<unsigned char>(buf[pos]))) t += buf[pos++];
    return t;
  };
  const std::string magic = token();
  if (magic != "Pf") fail(ErrorKind::Input, path + ": not a single-channel PFM (magic '" + magic + "')");
  int w = 0, h = 0;
  double scale = 0;
  try {
    w = std::stoi(token());
    h = std::stoi(token());
    scale = std::stod(token());
  } catch (const std::exception&) {
    fail(ErrorKind::Input, path + ": malformed PFM header");
  }
  ++pos;  // exactly one whitespace byte ends the header
  if (w <= 0 || h <= 0 || w > 1 << 16 || h > 1 << 16) fail(ErrorKind::Input, path + ": bad PFM size");
  const std::size_t need = std::size_t(w) * std::size_t(h) * sizeof(float);
  if (buf.size() < pos + need) fail(ErrorKind::Input, path + ": truncated PFM");
  if (scale > 0) fail(ErrorKind::Input, path + ": big-endian PFM is not supported");
  Image<float> out(w, h);
  for (int y = 0; y < h; ++y)
    std::memcpy(out.data() + std::size_t(h - 1 - y) * w, buf.data() + pos + std::size_t(y) * w * sizeof(float),
                std::size_t(w) * sizeof(float));
  return out;
}

}  // namespace dlsd::io
