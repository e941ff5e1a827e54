// deeplsd vp LINES|IMAGE [-o vps.json]: vanishing points of a set of segments (docs/refine.md).
// Output JSON: {"vps": [[x, y, w], ...], "assignment": [k or -1 per segment], "width", "height",
// "threshold"}; homogeneous unit VPs in pixels (x = column, y = row), w = 0 at infinity.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/io/lines_io.hpp"
#include "dlsd/lsd/lsd.hpp"
#include "dlsd/refine/vp.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {

// Shared with cmd_refine.cpp: the VP JSON document.
std::string vps_json(const std::vector<refine::Vp>& vps, const std::vector<int>& assignment, int width,
                     int height, double threshold) {
  std::ostringstream os;
  auto num = [](double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.17g", v);
    return std::string(b);
  };
  os << "{\n  \"width\": " << width << ",\n  \"height\": " << height
     << ",\n  \"threshold\": " << num(threshold) << ",\n  \"vps\": [";
  for (std::size_t k = 0; k < vps.size(); ++k)
    os << (k ? ",\n    " : "\n    ") << "[" << num(vps[k][0]) << ", " << num(vps[k][1]) << ", "
       << num(vps[k][2]) << "]";
  os << (vps.empty() ? "],\n" : "\n  ],\n") << "  \"assignment\": [";
  for (std::size_t i = 0; i < assignment.size(); ++i) os << (i ? ", " : "") << assignment[i];
  os << "]\n}\n";
  return os.str();
}

void write_vp_json_file(const std::string& path, const std::string& text, bool overwrite) {
  if (!overwrite && fs::exists(path))
    fail(ErrorKind::Usage, "'" + path + "' exists; pass --overwrite to replace it");
  std::ofstream f(path);
  f << text;
  if (!f) fail(ErrorKind::Input, "cannot write " + path);
}

namespace {

struct VpArgs {
  std::string input, out;
  bool overwrite = false, quiet = false;
  double min_length = 15;
  refine::VpOptions opt;
};

io::LinesFile load_segments(const VpArgs& a) {
  if (io::is_lines_extension(a.input)) return io::read_lines(a.input);
  // An image: LSD 1.6 segments longer than --min-length (as the York Urban VP evaluation does).
  const Image<std::uint8_t> img = io::load_gray(a.input);
  io::LinesFile f;
  f.width = img.width();
  f.height = img.height();
  for (const auto& d : lsd::detect(img.view()).lines)
    if (d.seg.length() > a.min_length) f.lines.push_back(d.seg);
  return f;
}

int run(const VpArgs& a) {
  const io::LinesFile f = load_segments(a);
  const refine::VpResult r = refine::detect_vps(f.lines, a.opt);
  const std::string text = vps_json(r.vps, r.assignment, f.width, f.height, a.opt.threshold);
  if (a.out.empty()) {
    std::cout << text;
  } else {
    write_vp_json_file(a.out, text, a.overwrite);
    if (!a.quiet)
      std::cerr << "deeplsd: " << r.vps.size() << " VPs from " << f.lines.size() << " segments -> " << a.out
                << "\n";
  }
  return 0;
}

Register reg{
    "vp", "Vanishing points of line segments (or of an image's LSD segments)", [](CLI::App& app) -> Runner {
      auto a = std::make_shared<VpArgs>();
      app.add_option("input", a->input, "segment file (.json .csv .txt .npy) or image")->required();
      app.add_option("-o,--output", a->out, "write the JSON here (default: stdout)");
      app.add_option("--threshold", a->opt.threshold, "inlier threshold on d_VP in pixels")
          ->capture_default_str();
      app.add_option("--min-support", a->opt.min_support, "segments a VP needs to be kept")
          ->capture_default_str();
      app.add_option("--max-vps", a->opt.max_models, "at most this many VPs (0 = no limit)")
          ->capture_default_str();
      app.add_option("--seed", a->opt.seed, "random seed (the result is deterministic for a seed)")
          ->capture_default_str();
      app.add_option("--min-length", a->min_length, "image input: keep LSD segments longer than this")
          ->capture_default_str();
      app.add_flag("--overwrite", a->overwrite, "replace an existing output file");
      app.add_flag("-q,--quiet", a->quiet, "no summary line on stderr");
      return [a]() { return run(*a); };
    }};

}  // namespace
}  // namespace dlsd::cli
