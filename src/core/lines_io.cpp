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

std::ofstream open_out(const std::string& path, std::ios::openmode mode) {
  std::ofstream f(path, mode);
  if (!f) fail(ErrorKind::Input, "cannot open '" + path + "' for writing");
  return f;
}

// ---- .npy (NumPy format 1.0, little-endian float32 '<f4', shape (N, 5) or (N, 2, 2)) ----
void write_npy(std::ostream& f, const LinesFile& lf, bool plain) {
  const bool sc = !plain && !lf.scores.empty();
  const Segments& lines = lf.lines;
  std::string header = "{'descr': '<f4', 'fortran_order': False, 'shape': (" + std::to_string(lines.size()) +
                       (sc ? ", 5), }" : ", 2, 2), }");
  // Magic (6) + version (2) + header length (2) + header, padded with spaces to 64 bytes + '\n'.
  const std::size_t total = 10 + header.size() + 1;
  header.append((64 - total % 64) % 64, ' ');
  header.push_back('\n');
  f.write("\x93NUMPY\x01\x00", 8);
  const auto hlen = static_cast<uint16_t>(header.size());
  const char hl[2] = {char(hlen & 0xff), char(hlen >> 8)};
  f.write(hl, 2);
  f.write(header.data(), std::streamsize(header.size()));
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const auto& s = lines[i];
    const float v[5] = {float(s.x1), float(s.y1), float(s.x2), float(s.y2), sc ? float(lf.scores[i]) : 0.f};
    f.write(reinterpret_cast<const char*>(v), std::streamsize(sc ? 5 : 4) * std::streamsize(sizeof(float)));
  }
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
  if (header.find("'fortran_order': True") != std::string::npos)
    bad(path, "fortran_order arrays unsupported");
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
  const bool with_score = shape.size() == 2 && shape[1] == 5;
  const bool ok = (shape.size() == 3 && shape[1] == 2 && shape[2] == 2) ||
                  (shape.size() == 2 && (shape[1] == 4 || shape[1] == 5));
  if (!ok || shape[0] < 0) bad(path, "shape must be (N, 2, 2), (N, 4) or (N, 5)");
  LinesFile out;
  const std::size_t n = std::size_t(shape[0]);
  const int cols = with_score ? 5 : 4;
  out.lines.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    double v[5] = {};
    if (f4) {
      float t[5];
      if (!f.read(reinterpret_cast<char*>(t), std::streamsize(cols) * 4)) bad(path, "truncated data");
      for (int k = 0; k < cols; ++k) v[k] = t[k];
    } else if (!f.read(reinterpret_cast<char*>(v), std::streamsize(cols) * 8)) {
      bad(path, "truncated data");
    }
    out.lines[i] = {v[0], v[1], v[2], v[3]};
    if (with_score) out.scores.push_back(v[4]);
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

void write_json(std::ostream& f, const LinesFile& lf) {
  nlohmann::ordered_json j;
  j["width"] = lf.width;
  j["height"] = lf.height;
  auto arr = nlohmann::ordered_json::array();
  for (const auto& s : lf.lines) arr.push_back({s.x1, s.y1, s.x2, s.y2});
  j["lines"] = std::move(arr);
  if (!lf.scores.empty()) j["scores"] = lf.scores;
  for (const auto& [k, v] : lf.extra) j[k] = v;
  f << j.dump(1) << "\n";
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
      if (it.key() == "scores")
        out.scores = std::move(v);
      else
        out.extra[it.key()] = std::move(v);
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

void write_csv(std::ostream& f, const LinesFile& lf) {
  const bool sc = !lf.scores.empty();
  f << (sc ? "x1,y1,x2,y2,score\n" : "x1,y1,x2,y2\n");
  for (std::size_t i = 0; i < lf.lines.size(); ++i) {
    const auto& s = lf.lines[i];
    f << s.x1 << ',' << s.y1 << ',' << s.x2 << ',' << s.y2;
    if (sc) f << ',' << lf.scores[i];
    f << '\n';
  }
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

void write_txt(std::ostream& f, const LinesFile& lf) {
  const bool sc = !lf.scores.empty();
  f << lf.lines.size() << '\n';
  for (std::size_t i = 0; i < lf.lines.size(); ++i) {
    const auto& s = lf.lines[i];
    f << s.x1 << ' ' << s.y1 << ' ' << s.x2 << ' ' << s.y2;
    if (sc) f << ' ' << lf.scores[i];
    f << '\n';
  }
}

LinesFile read_txt(const std::string& path) {
  std::ifstream f(path);
  if (!f) bad(path, "no such file or not readable");
  long long n = -1;
  std::string line;
  while (n < 0 && std::getline(f, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    char* end = nullptr;
    n = std::strtoll(line.c_str(), &end, 10);
    if (end == line.c_str() || n < 0 ||
        line.find_first_not_of(" \t\r", std::size_t(end - line.c_str())) != std::string::npos)
      bad(path, "first value must be the line count");
  }
  if (n < 0) bad(path, "first value must be the line count");
  LinesFile out;
  // Rows "x1 y1 x2 y2" or, with a score column, "x1 y1 x2 y2 score" (all rows alike).
  while (std::int64_t(out.lines.size()) < n && std::getline(f, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    double v[6];
    const int k = parse_numbers(line, v, 6);
    if (k != 4 && k != 5) bad(path, "row " + std::to_string(out.lines.size() + 1) + " needs 4 or 5 numbers");
    if ((k == 5) != (out.lines.empty() ? k == 5 : !out.scores.empty())) bad(path, "score column incomplete");
    out.lines.push_back({v[0], v[1], v[2], v[3]});
    if (k == 5) out.scores.push_back(v[4]);
  }
  if (std::int64_t(out.lines.size()) != n)
    bad(path, "expected " + std::to_string(n) + " lines, found " + std::to_string(out.lines.size()));
  return out;
}

}  // namespace

bool is_lines_extension(const std::string& path) {
  return !lines_format(path).empty();
}

std::string lines_format(const std::string& path) {
  const auto e = lower_ext(path);
  if (e == ".json" || e == ".csv" || e == ".txt" || e == ".npy") return e.substr(1);
  return "";
}

void write_lines(std::ostream& os, const LinesFile& f, const std::string& format, const WriteOptions& opt) {
  if (!f.scores.empty() && f.scores.size() != f.lines.size())
    fail(ErrorKind::Internal, "write_lines: scores.size() != lines.size()");
  os.precision(9);
  if (format == "json") return write_json(os, f);
  if (format == "csv") return write_csv(os, f);
  if (format == "txt") return write_txt(os, f);
  if (format == "npy") return write_npy(os, f, opt.plain_npy);
  fail(ErrorKind::Usage, "unknown lines format '" + format + "' (use json, csv, txt or npy)");
}

void write_lines(const std::string& path, const LinesFile& f, const WriteOptions& opt) {
  const std::string format = lines_format(path);
  if (format.empty())
    fail(ErrorKind::Usage,
         "unknown lines format '" + lower_ext(path) + "' for '" + path + "' (use .json, .csv, .txt or .npy)");
  auto os = open_out(path, format == "npy" ? std::ios::out | std::ios::binary : std::ios::out);
  write_lines(os, f, format, opt);
  os.flush();
  if (!os) fail(ErrorKind::Input, "write failed: '" + path + "'");
}

void check_image_size(const LinesFile& f, const std::string& path, int width, int height,
                      const std::string& what) {
  if (f.width <= 0 && f.height <= 0) return;
  if (f.width != width || f.height != height)
    fail(ErrorKind::Input, "segments in '" + path + "' are of a " + std::to_string(f.width) + "x" +
                               std::to_string(f.height) + " image, but " + what + " is " +
                               std::to_string(width) + "x" + std::to_string(height));
}

LinesFile read_lines(const std::string& path) {
  if (!std::filesystem::is_regular_file(path)) bad(path, "no such file");
  const auto e = lower_ext(path);
  LinesFile out;
  if (e == ".json")
    out = read_json(path);
  else if (e == ".csv")
    out = read_csv(path);
  else if (e == ".txt")
    out = read_txt(path);
  else if (e == ".npy")
    out = read_npy(path);
  else
    fail(ErrorKind::Usage,
         "unknown lines format '" + e + "' for '" + path + "' (use .json, .csv, .txt or .npy)");
  check_finite(path, out.lines);
  return out;
}

}  // namespace dlsd::io
