#include "batch.hpp"

#include <glob.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "dlsd/error.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {
namespace {

bool is_image_ext(const fs::path& p) {
  static const std::set<std::string> exts = {".jpg", ".jpeg", ".png",  ".ppm",  ".pgm", ".pbm",
                                             ".bmp", ".tif",  ".tiff", ".webp", ".pfm"};
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return exts.count(e) > 0;
}

void add_dir(const fs::path& dir, bool recursive, std::vector<std::string>& out) {
  std::error_code ec;
  if (recursive) {
    for (auto it = fs::recursive_directory_iterator(dir, ec); !ec && it != fs::recursive_directory_iterator();
         it.increment(ec))
      if (it->is_regular_file() && is_image_ext(it->path())) out.push_back(it->path().string());
  } else {
    for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec))
      if (it->is_regular_file() && is_image_ext(it->path())) out.push_back(it->path().string());
  }
  if (ec) fail(ErrorKind::Input, "cannot list folder " + dir.string() + ": " + ec.message());
}

}  // namespace

bool is_image_path(const std::string& path) {
  return is_image_ext(path);
}

namespace {
// True when the file starts like an image OpenCV reads (JPEG, PNG, PNM/PFM, BMP, TIFF, WebP):
// a list file is text. /dev/stdin redirected from a file is such a regular file.
bool looks_like_image(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  char b[12] = {};
  f.read(b, sizeof b);
  const auto n = f.gcount();
  const std::string h(b, std::size_t(std::max<std::streamsize>(n, 0)));
  auto starts = [&](const char* m, std::size_t len) {
    return h.size() >= len && h.compare(0, len, m, len) == 0;
  };
  return starts("\xFF\xD8\xFF", 3) || starts("\x89PNG", 4) || starts("BM", 2) || starts("II*\0", 4) ||
         starts("MM\0*", 4) || (starts("RIFF", 4) && h.size() >= 12 && h.compare(8, 4, "WEBP") == 0) ||
         (h.size() >= 3 && h[0] == 'P' && std::strchr("123456Ff", h[1]) &&
          std::isspace(static_cast<unsigned char>(h[2])));
}
}  // namespace

std::vector<std::string> expand_inputs(const std::vector<std::string>& inputs, bool recursive) {
  std::vector<std::string> out;
  for (const std::string& in : inputs) {
    if (in == "-") {
      if (inputs.size() != 1)
        fail(ErrorKind::Usage, "'-' (an image on standard input) must be the only input");
      out.push_back(in);
      continue;
    }
    if (in.find_first_of("*?[") != std::string::npos && !fs::exists(in)) {
      glob_t g{};
      if (glob(in.c_str(), 0, nullptr, &g) == 0)
        for (std::size_t i = 0; i < g.gl_pathc; ++i)
          if (is_image_ext(g.gl_pathv[i])) out.emplace_back(g.gl_pathv[i]);
      globfree(&g);
      continue;
    }
    std::error_code ec;
    if (!fs::exists(in, ec)) fail(ErrorKind::Input, "input not found: " + in);
    if (fs::is_directory(in, ec)) {
      add_dir(in, recursive, out);
    } else if (is_image_ext(in) || !fs::is_regular_file(in, ec) || looks_like_image(in)) {
      out.push_back(in);  // an image, or a stream (pipe, /dev/stdin) that holds one
    } else {
      std::ifstream f(in);
      if (!f) fail(ErrorKind::Input, "cannot read list file " + in);
      const fs::path base = fs::path(in).parent_path();
      std::string line;
      while (std::getline(f, line)) {
        while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
        if (line.empty() || line[0] == '#') continue;
        fs::path p(line);
        out.push_back((p.is_absolute() ? p : base / p).string());
      }
    }
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  if (out.empty()) fail(ErrorKind::Input, "no images found in the given inputs");
  return out;
}

namespace {

// An integer environment variable; `fallback` when unset; Error(Usage) naming it when malformed.
long env_int(const EnvLookup& env, const char* name, long fallback) {
  const char* v = env(name);
  if (!v || !*v) return fallback;
  try {
    std::size_t n = 0;
    const long x = std::stol(v, &n);
    if (n == std::strlen(v)) return x;
  } catch (const std::exception&) {
  }
  fail(ErrorKind::Usage, std::string("--shard auto: ") + name + "='" + v + "' is not an integer");
}

Shard shard_from_environment(const EnvLookup& env) {
  Shard s;
  std::string from;
  if (env("SLURM_ARRAY_TASK_ID")) {
    const long id = env_int(env, "SLURM_ARRAY_TASK_ID", 0), min = env_int(env, "SLURM_ARRAY_TASK_MIN", 0);
    const long step = env_int(env, "SLURM_ARRAY_TASK_STEP", 1);
    long count = env_int(env, "SLURM_ARRAY_TASK_COUNT", -1);
    if (count < 0) {
      const long max = env_int(env, "SLURM_ARRAY_TASK_MAX", -1);
      if (max < 0)
        fail(ErrorKind::Usage,
             "--shard auto: SLURM_ARRAY_TASK_ID is set but neither SLURM_ARRAY_TASK_COUNT nor "
             "SLURM_ARRAY_TASK_MAX");
      count = step > 0 ? (max - min) / step + 1 : -1;
    }
    if (step < 1 || (id - min) % step != 0)
      fail(ErrorKind::Usage, "--shard auto: the Slurm array is not a regular range (give --shard I/N)");
    s.index = int((id - min) / step);
    s.count = int(count);
    from = "Slurm array";
  } else if (env("JOB_COMPLETION_INDEX")) {
    s.index = int(env_int(env, "JOB_COMPLETION_INDEX", 0));
    s.count = int(env_int(env, "JOB_COMPLETIONS", -1));
    if (s.count < 0)
      fail(ErrorKind::Usage,
           "--shard auto: JOB_COMPLETION_INDEX is set but JOB_COMPLETIONS is not; set it in "
           "the Job manifest to spec.completions (docs/scale-out.md)");
    from = "Kubernetes Indexed Job";
  } else {
    fail(ErrorKind::Usage,
         "--shard auto: neither a Slurm array (SLURM_ARRAY_TASK_ID) nor a Kubernetes Indexed "
         "Job (JOB_COMPLETION_INDEX) is in the environment; give --shard I/N");
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count)
    fail(ErrorKind::Usage, "--shard auto: the " + from + " gives shard " + std::to_string(s.index) + " of " +
                               std::to_string(s.count) + ", outside 0 <= I < N");
  return s;
}

}  // namespace

Shard parse_shard(const std::string& spec, const EnvLookup& env) {
  if (spec == "auto") return shard_from_environment(env);
  Shard s;
  const auto slash = spec.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    std::size_t a = 0, b = 0;
    s.index = std::stoi(spec.substr(0, slash), &a);
    s.count = std::stoi(spec.substr(slash + 1), &b);
    if (a != slash || b != spec.size() - slash - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    fail(ErrorKind::Usage, "--shard expects I/N (e.g. 0/4) or auto, got '" + spec + "'");
  }
  if (s.count < 1 || s.index < 0 || s.index >= s.count)
    fail(ErrorKind::Usage, "--shard I/N needs 0 <= I < N, got '" + spec + "'");
  return s;
}

std::vector<std::string> apply_shard(const std::vector<std::string>& items, Shard s) {
  std::vector<std::string> out;
  for (std::size_t i = 0; i < items.size(); ++i)
    if (int(i % std::size_t(s.count)) == s.index) out.push_back(items[i]);
  return out;
}

namespace {
// The stem prefixed with the last `k` parent folders, joined by "__" (a/b/c.jpg, k = 1: b__c).
std::string name_at_depth(const fs::path& p, int k) {
  std::string name = p.stem().string();
  fs::path dir = p.parent_path();
  for (int i = 0; i < k && !dir.filename().empty(); ++i, dir = dir.parent_path())
    name = dir.filename().string() + "__" + name;
  return name;
}
}  // namespace

std::vector<std::string> output_paths(const std::vector<std::string>& inputs, const std::string& out_dir,
                                      const std::string& suffix) {
  // Each input gets the fewest parent folders that make its name unique in the batch
  // (strecha/fountain/images/0000.jpg and strecha/herzjesu/images/0000.jpg need two).
  constexpr int kMaxDepth = 16;
  std::vector<std::map<std::string, int>> count(kMaxDepth + 1);
  for (const auto& in : inputs)
    for (int k = 0; k <= kMaxDepth; ++k) ++count[std::size_t(k)][name_at_depth(in, k)];
  std::vector<std::string> out;
  out.reserve(inputs.size());
  for (const auto& in : inputs) {
    int k = 0;
    while (k < kMaxDepth && count[std::size_t(k)][name_at_depth(in, k)] > 1) ++k;
    out.push_back((fs::path(out_dir) / (name_at_depth(in, k) + suffix)).string());
  }
  return out;
}

Progress::Progress(std::string label, std::size_t total, bool quiet)
    : label_(std::move(label)),
      total_(total),
      tty_(isatty(2) != 0),
      quiet_(quiet),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

void Progress::tick(std::size_t n, bool failed) {
  done_ += n;
  if (failed) failed_ += n;
  draw(false);
}

void Progress::finish() {
  draw(true);
}

void Progress::draw(bool final) {
  if (quiet_) return;
  const auto now = std::chrono::steady_clock::now();
  const double el = std::chrono::duration<double>(now - start_).count();
  if (!final && tty_ && now - last_draw_ < std::chrono::milliseconds(200)) return;
  const std::size_t step = std::max<std::size_t>(1, total_ / 20);
  if (!final && !tty_ && done_ < last_plain_ + step && done_ != total_) return;
  if (!tty_ && printed_ == done_) return;  // this count is already on its own line
  last_draw_ = now;
  last_plain_ = done_;
  const double rate = el > 0 ? double(done_) / el : 0.0;
  const double eta = rate > 0 ? double(total_ - std::min(done_, total_)) / rate : 0.0;
  char buf[256];
  const int width = 30;
  const int filled = total_ ? int(width * double(done_) / double(total_)) : width;
  std::string bar(std::size_t(std::clamp(filled, 0, width)), '#');
  bar.resize(width, '.');
  std::snprintf(buf, sizeof buf, "%s [%s] %zu/%zu  %.2f/s  elapsed %.0fs  ETA %.0fs%s", label_.c_str(),
                bar.c_str(), done_, total_, rate, el, eta,
                failed_ ? (" failed " + std::to_string(failed_)).c_str() : "");
  if (tty_) {
    std::fprintf(stderr, "\r%s\033[K%s", buf, final ? "\n" : "");
  } else {
    std::fprintf(stderr, "%s\n", buf);
    printed_ = done_;
  }
}

}  // namespace dlsd::cli
