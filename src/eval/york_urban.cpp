#include "dlsd/eval/york_urban.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "dlsd/error.hpp"
#include "dlsd/io/number_rows.hpp"

namespace dlsd::eval {
namespace fs = std::filesystem;
namespace {

std::vector<std::vector<double>> read_rows(const fs::path& p) {
  return io::read_number_rows(p.string(), "York Urban");
}

// 3 x M matrix of column directions, each normalised.
std::vector<Vec3> read_dirs(const fs::path& p) {
  const auto rows = read_rows(p);
  if (rows.size() != 3 || rows[0].size() != rows[1].size() || rows[0].size() != rows[2].size() ||
      rows[0].empty())
    fail(ErrorKind::Input, "York Urban: " + p.string() + " is not a 3xM matrix");
  std::vector<Vec3> d;
  for (std::size_t c = 0; c < rows[0].size(); ++c) {
    Vec3 v(rows[0][c], rows[1][c], rows[2][c]);
    if (!(v.norm() > 0) || !v.allFinite())
      fail(ErrorKind::Input, "York Urban: bad direction in " + p.string());
    d.push_back(v.normalized());
  }
  return d;
}

Intrinsics read_camera(const fs::path& p) {
  std::ifstream f(p);
  if (!f) fail(ErrorKind::Input, "York Urban: cannot read " + p.string());
  std::map<std::string, double> kv;
  std::string line;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream is(line);
    std::string k;
    double v;
    if (is >> k >> v) kv[k] = v;
  }
  for (const char* k : {"focal_px", "pp_x", "pp_y"})
    if (!kv.count(k)) fail(ErrorKind::Input, "York Urban: " + p.string() + " lacks " + k);
  Intrinsics K{kv["focal_px"], kv["pp_x"] - 1.0, kv["pp_y"] - 1.0};
  validate(K);
  return K;
}

}  // namespace

bool is_york_urban_layout(const std::string& root) {
  return fs::is_directory(fs::path(root) / "images") && fs::is_directory(fs::path(root) / "gt") &&
         fs::exists(fs::path(root) / "camera.txt");
}

YorkUrbanSet load_york_urban(const std::string& root_s) {
  const fs::path root(root_s);
  if (!is_york_urban_layout(root_s))
    fail(ErrorKind::Input, "York Urban: " + root_s + " lacks images/, gt/ or camera.txt");
  YorkUrbanSet set;
  set.K = read_camera(root / "camera.txt");
  std::vector<fs::path> imgs;
  for (const auto& e : fs::directory_iterator(root / "images"))
    if (e.is_regular_file() && e.path().extension() == ".jpg") imgs.push_back(e.path());
  std::sort(imgs.begin(), imgs.end());
  if (imgs.empty()) fail(ErrorKind::Input, "York Urban: no .jpg in " + (root / "images").string());
  for (const fs::path& ip : imgs) {
    YorkUrbanImage im;
    im.id = ip.stem().string();
    im.image_path = ip.string();
    const fs::path lp = root / "gt" / (im.id + "_lines.txt");
    for (const auto& r : read_rows(lp)) {
      if (r.size() != 5)
        fail(ErrorKind::Input, "York Urban: " + lp.string() + ": rows must be x1 y1 x2 y2 vp");
      im.gt_lines.push_back({r[0] - 1, r[1] - 1, r[2] - 1, r[3] - 1});
      im.labels.push_back(int(r[4]));
    }
    im.yud_dirs = read_dirs(root / "gt" / (im.id + "_GroundTruthVP_CamParams.txt"));
    const fs::path yp = root / "yudplus_vps" / (im.id + "_vps.txt");
    im.yudplus_dirs = fs::exists(yp) ? read_dirs(yp) : im.yud_dirs;
    set.images.push_back(std::move(im));
  }
  return set;
}

}  // namespace dlsd::eval
