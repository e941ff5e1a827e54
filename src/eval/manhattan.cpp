#include "dlsd/eval/manhattan.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <random>

#include "dlsd/error.hpp"
#include "dlsd/gt/paint.hpp"
#include "dlsd/io/image_io.hpp"

namespace dlsd::eval {
namespace {

constexpr double kPi = std::numbers::pi;

using Mat3 = Eigen::Matrix3d;

Mat3 rotation(double yaw, double pitch, double roll) {
  const Mat3 ry = Eigen::AngleAxisd(yaw, Vec3::UnitY()).toRotationMatrix();
  const Mat3 rx = Eigen::AngleAxisd(pitch, Vec3::UnitX()).toRotationMatrix();
  const Mat3 rz = Eigen::AngleAxisd(roll, Vec3::UnitZ()).toRotationMatrix();
  return rz * rx * ry;
}

struct Camera {
  Mat3 R;  // camera = R * world (both frames x right, y down, z forward)
  Intrinsics K;
  bool project(const Vec3& world, Point2& px) const {
    const Vec3 c = R * world;
    if (c.z() < 0.3) return false;
    px = {K.f * c.x() / c.z() + K.px, K.f * c.y() / c.z() + K.py};
    return true;
  }
};

// An axis-aligned quad in the world: corner o and edges along axes a and b (0 = X, 1 = Y, 2 = Z).
struct Quad {
  Vec3 o, ea, eb;
  int axis_a, axis_b;
};

// Projects a quad: its polygon and its 4 edges with their direction labels (1 + axis).
bool project_quad(const Camera& cam, const Quad& q, double value, ManhattanScene& sc,
                  std::vector<gt::ConvexPolygon>& polys) {
  const std::array<Vec3, 4> w{q.o, q.o + q.ea, q.o + q.ea + q.eb, q.o + q.eb};
  gt::ConvexPolygon p{{}, value};
  for (const Vec3& c : w) {
    Point2 px;
    if (!cam.project(c, px)) return false;
    p.v.push_back(px);
  }
  polys.push_back(p);
  for (int i = 0; i < 4; ++i) {
    const Point2 &a = p.v[std::size_t(i)], &b = p.v[std::size_t((i + 1) % 4)];
    sc.lines.push_back({a.x, a.y, b.x, b.y});
    sc.labels.push_back(1 + (i % 2 == 0 ? q.axis_a : q.axis_b));
  }
  return true;
}

// A 56 deg horizontal field of view, the principal point at the centre.
Intrinsics manhattan_intrinsics(int w, int h) {
  return {0.95 * w, (w - 1) / 2.0, (h - 1) / 2.0};
}

}  // namespace

ManhattanScene make_manhattan_scene(int w, int h, std::uint64_t seed) {
  if (w < 64 || h < 64) fail(ErrorKind::Usage, "make_manhattan_scene: at least 64 x 64 pixels");
  std::mt19937_64 rng(seed * 0x9E3779B97F4A7C15ull + 17);
  auto U = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  Camera cam;
  cam.R = rotation(U(-0.9, 0.9), U(-0.2, 0.2), U(-0.07, 0.07));
  cam.K = manhattan_intrinsics(w, h);
  ManhattanScene sc;
  sc.K = cam.K;
  const Mat3 flip = Eigen::Vector3d(1, -1, 1).asDiagonal();
  for (int a = 0; a < 3; ++a) sc.dirs.push_back(flip * cam.R * Vec3::Unit(a));
  // Boxes on the ground (y = 1.6 below the camera), painted far to near.
  struct Box {
    Vec3 lo, size;
    double grey;
  };
  std::vector<Box> boxes;
  const Mat3 Rt = cam.R.transpose();
  for (int k = 0; k < 14; ++k) {
    // Place along the viewing direction so that most boxes are in view.
    const Vec3 ahead = Rt * Vec3(U(-0.7, 0.7), 0, 1).normalized() * U(9, 40);
    const Vec3 size(U(2, 8), U(2, 12), U(2, 8));
    boxes.push_back(
        {Vec3(ahead.x() - size.x() / 2, 1.6 - size.y(), ahead.z() - size.z() / 2), size, U(60, 210)});
  }
  std::sort(boxes.begin(), boxes.end(), [](const Box& a, const Box& b) {
    return (a.lo + a.size / 2).norm() > (b.lo + b.size / 2).norm();
  });
  std::vector<gt::ConvexPolygon> polys;
  const std::array<double, 3> shade{0.78, 1.12, 1.0};  // faces normal to X, Y, Z
  for (const Box& b : boxes) {
    for (int axis = 0; axis < 3; ++axis)
      for (int side = 0; side < 2; ++side) {
        // The face normal to `axis` at lo or lo + size; visible when the camera (origin) is on
        // its outer side.
        const double at = b.lo[axis] + side * b.size[axis];
        if ((side ? 0 - at : at - 0) <= 0) continue;
        const int ua = (axis + 1) % 3, ub = (axis + 2) % 3;
        Vec3 o = b.lo;
        o[axis] = at;
        const Quad face{o, Vec3::Unit(ua) * b.size[ua], Vec3::Unit(ub) * b.size[ub], ua, ub};
        const double grey = std::clamp(b.grey * shade[std::size_t(axis)], 10.0, 245.0);
        if (!project_quad(cam, face, grey, sc, polys)) continue;
        if (axis == 1) continue;  // windows on the walls only
        const int na = std::max(1, int(b.size[ua] / 2.5)), nb = std::max(1, int(b.size[ub] / 2.5));
        for (int i = 0; i < na; ++i)
          for (int j = 0; j < nb; ++j) {
            const double da = b.size[ua] / na, db = b.size[ub] / nb;
            Vec3 wo = o + Vec3::Unit(ua) * (i * da + 0.25 * da) + Vec3::Unit(ub) * (j * db + 0.25 * db);
            const Quad win{wo, Vec3::Unit(ua) * 0.5 * da, Vec3::Unit(ub) * 0.5 * db, ua, ub};
            project_quad(cam, win, grey * U(0.35, 0.65), sc, polys);
          }
      }
  }
  // Clutter in front (foliage, signs, people): random quadrilaterals whose edges point at no VP.
  for (int k = 0; k < 30; ++k) {
    const double cx = U(0, w), cy = U(0.3 * h, h), r = U(4, 0.06 * w), a0 = U(0, 2 * kPi);
    gt::ConvexPolygon q{{}, U(20, 235)};
    for (int i = 0; i < 4; ++i) {
      const double a = a0 + i * kPi / 2 + U(-0.4, 0.4);
      q.v.push_back({cx + r * std::cos(a), cy + r * std::sin(a)});
    }
    polys.push_back(q);
  }
  Image<float> f(w, h, 0.0f);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) f(x, y) = float(150 + 40.0 * (h - y) / h);  // smooth sky
  gt::paint_convex_polygons(f, polys);
  cv::Mat m(h, w, CV_32FC1, f.data()), blurred;
  cv::GaussianBlur(m, blurred, cv::Size(0, 0), 0.6);
  std::normal_distribution<double> noise(0, 3.0);
  sc.image = Image<std::uint8_t>(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      sc.image(x, y) = std::uint8_t(std::clamp(std::lround(blurred.at<float>(y, x) + noise(rng)), 0L, 255L));
  // Keep the lines whose both endpoints lie in the image (the others are partly outside).
  Segments in;
  std::vector<int> lab;
  for (std::size_t i = 0; i < sc.lines.size(); ++i) {
    const Segment& s = sc.lines[i];
    const bool ok = std::min({s.x1, s.x2, s.y1, s.y2}) >= 0 && std::max(s.x1, s.x2) <= w - 1 &&
                    std::max(s.y1, s.y2) <= h - 1 && s.length() >= 10;
    if (ok) in.push_back(s), lab.push_back(sc.labels[i]);
  }
  sc.lines = std::move(in);
  sc.labels = std::move(lab);
  return sc;
}

void write_manhattan_set(const std::string& dir, int count, std::uint64_t seed, int w, int h) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(fs::path(dir) / "images", ec);
  fs::create_directories(fs::path(dir) / "gt", ec);
  if (ec) fail(ErrorKind::Input, "cannot create " + dir + ": " + ec.message());
  for (int i = 0; i < count; ++i) {
    const ManhattanScene sc = make_manhattan_scene(w, h, seed + std::uint64_t(i));
    char id[32];
    std::snprintf(id, sizeof id, "m%04d", i);
    io::save_image((fs::path(dir) / "images" / (std::string(id) + ".jpg")).string(), sc.image.data(), w, h,
                   1);
    std::ofstream lines(fs::path(dir) / "gt" / (std::string(id) + "_lines.txt"));
    lines.precision(10);
    for (std::size_t k = 0; k < sc.lines.size(); ++k)  // 1-based, as York Urban
      lines << sc.lines[k].x1 + 1 << ' ' << sc.lines[k].y1 + 1 << ' ' << sc.lines[k].x2 + 1 << ' '
            << sc.lines[k].y2 + 1 << ' ' << sc.labels[k] << '\n';
    std::ofstream vp(fs::path(dir) / "gt" / (std::string(id) + "_GroundTruthVP_CamParams.txt"));
    vp.precision(12);
    vp << "# 3 columns = the VP directions (York Urban convention), synthetic seed "
       << seed + std::uint64_t(i) << '\n';
    for (int r = 0; r < 3; ++r) vp << sc.dirs[0][r] << ' ' << sc.dirs[1][r] << ' ' << sc.dirs[2][r] << '\n';
    if (!lines || !vp)
      fail(ErrorKind::Input, "cannot write the ground truth of " + std::string(id) + " in " + dir);
  }
  const Intrinsics K = manhattan_intrinsics(w, h);
  std::ofstream cam(fs::path(dir) / "camera.txt");
  cam.precision(12);
  cam << "# synthetic Manhattan scenes (dlsd::eval::write_manhattan_set); pp 1-based as York Urban\n"
      << "focal_px " << K.f << "\npp_x " << K.px + 1 << "\npp_y " << K.py + 1 << '\n';
  if (!cam) fail(ErrorKind::Input, "cannot write " + dir + "/camera.txt");
}

}  // namespace dlsd::eval
