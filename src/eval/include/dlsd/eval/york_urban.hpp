// Loader of the York Urban layout of ../shared/data/yorkurban-val (see its README):
//   images/<id>.jpg, gt/<id>_lines.txt ("x1 y1 x2 y2 vp", MATLAB 1-based, vp 1..3, 0 = none),
//   gt/<id>_GroundTruthVP_CamParams.txt (3x3, columns = directions), optional
//   yudplus_vps/<id>_vps.txt (3xM, YUD+), camera.txt (focal_px, pp_x, pp_y, 1-based).
// Everything is converted to 0-based pixel coordinates.
#pragma once

#include <string>
#include <vector>

#include "dlsd/eval/vp_metrics.hpp"

namespace dlsd::eval {

struct YorkUrbanImage {
  std::string id, image_path;
  Segments gt_lines;               // 0-based
  std::vector<int> labels;         // 1..3, 0 = none
  std::vector<Vec3> yud_dirs;      // the 3 YUD directions (unit)
  std::vector<Vec3> yudplus_dirs;  // YUD+ directions (unit); = yud_dirs when the file is absent
};

struct YorkUrbanSet {
  Intrinsics K;                        // 0-based principal point
  std::vector<YorkUrbanImage> images;  // sorted by id
};

// Throws dlsd::Error(Input) naming the file for a missing or malformed part.
YorkUrbanSet load_york_urban(const std::string& root);
bool is_york_urban_layout(const std::string& root);

}  // namespace dlsd::eval
