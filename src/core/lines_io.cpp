// Segment file readers and writers; formats are documented in dlsd/io/lines_io.hpp.
#include "dlsd/io/lines_io.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dlsd/error.hpp"

namespace dlsd::io {
namespace {

std::string lower_ext(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e;
}

[[noreturn]] void bad(const std::string& path, const std::string& why) {
  fail(ErrorKind::Input, "cannot read lines from '" + path + "': " + why);
}

void check_finite(const std::string& path, const Segments& s) {
  for (std::size_t i = 0; i < s.size(); ++i)
    if (!std::isfinite(s[i].x1) || !std::isfinite(s[i].y1) || !std::isfinite(s[i].x2) ||
        !std::isfinite(s[i].y2))
      bad(path, "line " + std::to_string(i) + " has a non-finite coordinate");
}

std::ofstream open_out(const std::string& path, std::ios::openmode mode = std::ios::out) {
  std::ofstream f(path, mode);
  if (!f) fail(ErrorKind::Input, "cannot open '" + path + "' for writing");
  f.precision(9);
  return f;
}

// ---- .npy (NumPy format 1.0, little-endian float32 '<f4', shape (N, 2, 2)) ----
void write_npy(const std::string& path, const Segments& lines) {
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" +
                       std::to_string(lines.size()) + ", 2, 2), }";
  // Magic (6) + version (2) + header length (2) + header, padded with spaces to 64 bytes + '\n'.
  const std::size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  auto f = open_out(path, std::ios::binary);
  f.write("\x93NUMPY\x01\x00", 8);
  const auto hlen = static_cast<uint16_t>(header.size());
  const char hl[2] = {char(hlen & 0xff), char(hlen >> 8)};
  f.write(hl, 2);
  f.write(header.data(), std::streamsize(header.size()));
  for (const auto& s : lines) {
    const float v[4] = {float(s.x1), float(s.y1), float(s.x2), float(s.y2)};
    f.write(reinterpret_cast<const char*>(v), sizeof v);
  }
  if (!f) fail(ErrorKind::Input, "write failed: '" + path + "'");
}

LinesFile read_npy(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) bad(path, "no such file or not readable");
  char magic[8];
  if (!f.read(magic, 8) || std::memcmp(magic, "\x93NUMPY", 6) != 0) bad(path, "not a .npy file");
  std::size_t hlen = 0;
  if (magic[6] == 1) {
    unsigned char b[2];
    if (!f.read(reinterpret_cast<char*>(b), 2)) bad(path, "truncated header");
    hlen = b[0] | (std::size_t(b[1]) << 8);
  } else if (magic[6] == 2 || magic[6] == 3) {
    unsigned char b[4];
    if (!f.read(reinterpret_cast<char*>(b), 4)) bad(path, "truncated header");
    hlen = b[0] | (std::size_t(b[1]) << 8) | (std::size_t(b[2]) << 16) | (std::size_t(b[3]) << 24);
  } else {
    bad(path, "unsupported .npy version " + std::to_string(int(magic[6])));
  }
  if (hlen > 65536) bad(path, "header too long");
  std::string header(hlen, '\0');
  if (!f.read(header.data(), std::streamsize(hlen))) bad(path, "truncated header");
  const bool f4 = header.find("'<f4'") != std::string::npos;
  const bool f8 = header.find("'<f8'") != std::string::npos;
  if (!f4 && !f8) bad(path, "dtype must be little-endian float32 or float64");
  if (header.find("'fortran_order': True") != std::string::npos) bad(path, "fortran_order arrays unsupported");
  const auto sp = header.find("'shape': (");
  if (sp == std::string::npos) bad(path, "no shape in header");
  std::vector<long long> shape;
  std::istringstream ss(header.substr(sp + 10));
  for (;;) {
    long long v;
    if (!(ss >> v)) break;
    shape.push_back(v);
    char c;
    ss >> c;
    if (c == ')') break;
  }
  const bool ok = (shape.size() == 3 && shape[1] == 2 && shape[2] == 2) ||
                  (shape.size() == 2 && shape[1] == 4);
  if (!ok || shape[0] < 0) bad(path, "shape must be (N, 2, 2) or (N, 4)");
  LinesFile out;
  const std::size_t n = std::size_t(shape[0]);
  out.lines.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    double v[4];
    if (f4) {
      float t[4];
      if (!f.read(reinterpret_cast<char*>(t), sizeof t)) bad(path, "truncated data");
      for (int k = 0; k < 4; ++k) v[k] = t[k];
    } else if (!f.read(reinterpret_cast<char*>(v), sizeof v)) {
      bad(path, "truncated data");
    }
    out.lines[i] = {v[0], v[1], v[2], v[3]};
  }
  return out;
}

}  // namespace

namespace {

// True when j is an array of numbers (copied to v).
bool numeric_array(const nlohmann::json& j, std::vector<double>& v) {
  if (!j.is_array()) return false;
  for (const auto& x : j) {
    if (!x.is_number()) return false;
    v.push_back(x.get<double>());
  }
  return true;
}

void write_json(const std::string& path, const LinesFile& lf) {
  nlohmann::ordered_json j;
  j["width"] = lf.width;
  j["height"] = lf.height;
  auto arr = nlohmann::ordered_json::array();
  for (const auto& s : lf.lines) arr.push_back({s.x1, s.y1, s.x2, s.y2});
  j["lines"] = std::move(arr);
  if (!lf.scores.empty()) j["scores"] = lf.scores;
  for (const auto& [k, v] : lf.extra) j[k] = v;
  auto f = open_out(path);
  f << j.dump(1) << "\n";
  if (!f) fail(ErrorKind::Input, "write failed: '" + path + "'");
}

LinesFile read_json(const std::string& path) {
  std::ifstream f(path);
  if (!f) bad(path, "no such file or not readable");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(f);
  } catch (const std::exception& e) {
    bad(path, std::string("invalid JSON: ") + e.what());
  }
  if (!j.is_object() || !j.contains("lines") || !j["lines"].is_array())
    bad(path, "expected an object with a \"lines\" array");
  LinesFile out;
  try {
    out.width = j.value("width", 0);
    out.height = j.value("height", 0);
    for (const auto& l : j["lines"]) {
      if (!l.is_array() || l.size() != 4) bad(path, "each line must be [x1, y1, x2, y2]");
      out.lines.push_back({l[0].get<double>(), l[1].get<double>(), l[2].get<double>(), l[3].get<double>()});
    }
    for (auto it = j.begin(); it != j.end(); ++it) {
      std::vector<double> v;
      if (it.key() == "lines" || !numeric_array(*it, v)) continue;  // not a per-line array
      if (v.size() != out.lines.size())
        bad(path, "\"" + it.key() + "\" has " + std::to_string(v.size()) + " values for " +
                      std::to_string(out.lines.size()) + " lines");
      if (it.key() == "scores") out.scores = std::move(v);
      else out.extra[it.key()] = std::move(v);
    }
  } catch (const nlohmann::json::exception& e) {
    bad(path, std::string("unexpected JSON content: ") + e.what());
  }
  return out;
}

// Parses up to `max` numbers with strtod (which, unlike operator>>, reads "nan"/"inf", so that
// they are reported as non-finite instead of as a short row).
int parse_numbers(const std::string& line, double* v, int max) {
  const char* p = line.c_str();
  int n = 0;
  while (n < max) {
    char* end = nullptr;
    const double x = std::strtod(p, &end);
    if (end == p) break;
    v[n++] = x;
    p = end;
  }
  return n;
}

void write_csv(const std::string& path, const LinesFile& lf) {
  auto f = open_out(path);
  const bool sc = !lf.scores.empty();
  f << (sc ? "x1,y1,x2,y2,score\n" : "x1,y1,x2,y2\n");
  for (std::size_t i = 0; i < lf.lines.size(); ++i) {
    const auto& s = lf.lines[i];
    f << s.x1 << ',' << s.y1 << ',' << s.x2 << ',' << s.y2;
    if (sc) f << ',' << lf.scores[i];
    f << '\n';
  }
  if (!f) fail(ErrorKind::Input, "write failed: '" + path + "'");
}

LinesFile read_csv(const std::string& path) {
  std::ifstream f(path);
  if (!f) bad(path, "no such file or not readable");
  LinesFile out;
  std::string line;
  std::size_t row = 0;
  while (std::getline(f, line)) {
    ++row;
    if (line.empty() || line.find_first_not_of(" \t\r") == std::string::npos) continue;
    if (row == 1 && line.find_first_of("xy") != std::string::npos) continue;  // header
    std::replace(line.begin(), line.end(), ',', ' ');
    double v[5];
    const int n = parse_numbers(line, v, 5);
    if (n < 4) bad(path, "row " + std::to_string(row) + " has fewer than 4 numbers");
    out.lines.push_back({v[0], v[1], v[2], v[3]});
    if (n == 5) out.scores.push_back(v[4]);
  }
  if (!out.scores.empty() && out.scores.size() != out.lines.size()) bad(path, "score column incomplete");
  return out;
}

void write_txt(const std::string& path, const LinesFile& lf) {
  auto f = open_out(path);
  f << lf.lines.size() << '\n';
  for (const auto& s : lf.lines) f << s.x1 << ' ' << s.y1 << ' ' << s.x2 << ' ' << s.y2 << '\n';
  if (!f) fail(ErrorKind::Input, "write failed: '" + path + "'");
}

LinesFile read_txt(const std::string& path) {
  std::ifstream f(path);
  if (!f) bad(path, "no such file or not readable");
  long long n = -1;
  if (!(f >> n) || n < 0) bad(path, "first value must be the line count");
  LinesFile out;
  for (long long i = 0; i < n; ++i) {
    Segment s;
    if (!(f >> s.x1 >> s.y1 >> s.x2 >> s.y2))
      bad(path, "expected " + std::to_string(n) + " lines, found " + std::to_string(i));
    out.lines.push_back(s);
  }
  return out;
}

}  // namespace

bool is_lines_extension(const std::string& path) {
  const auto e = lower_ext(path);
  return e == ".json" || e == ".csv" || e == ".txt" || e == ".npy";
}

void write_lines(const std::string& path, const LinesFile& f) {
  if (!f.scores.empty() && f.scores.size() != f.lines.size())
    fail(ErrorKind::Internal, "write_lines: scores.size() != lines.size()");
  const auto e = lower_ext(path);
  if (e == ".json") return write_json(path, f);
  if (e == ".csv") return write_csv(path, f);
  if (e == ".txt") return write_txt(path, f);
  if (e == ".npy") return write_npy(path, f.lines);
  fail(ErrorKind::Usage, "unknown lines format '" + e + "' for '" + path + "' (use .json, .csv, .txt or .npy)");
}

LinesFile read_lines(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) bad(path, "no such file");
  const auto e = lower_ext(path);
  LinesFile out;
  if (e == ".json") out = read_json(path);
  else if (e == ".csv") out = read_csv(path);
  else if (e == ".txt") out = read_txt(path);
  else if (e == ".npy") out = read_npy(path);
  else fail(ErrorKind::Usage, "unknown lines format '" + e + "' for '" + path + "' (use .json, .csv, .txt or .npy)");
  check_finite(path, out.lines);
  return out;
}

}  // namespace dlsd::io
