#include "dlsd/gt/homography.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <string>

#include "dlsd/error.hpp"
#include "dlsd/gt/rasterize.hpp"

namespace dlsd::gt {
namespace {

using P4 = std::array<Eigen::Vector2d, 4>;

Eigen::Vector2d centroid(const P4& p) {
  return (p[0] + p[1] + p[2] + p[3]) / 4.0;
}

// Uniform in [a, b) also when b < a (numpy's uniform accepts that order; std's does not).
double uniform(std::mt19937_64& rng, double a, double b) {
  return a + (b - a) * std::uniform_real_distribution<double>(0.0, 1.0)(rng);
}

// floor(U(0, n)) as the reference's `valid[uniform(0, n).astype(int)]`.
int pick(std::mt19937_64& rng, int n) {
  return std::min(n - 1, int(uniform(rng, 0.0, double(n))));
}

// 4-point DLT with h33 = 1 (the reference solves the same 8x8 system by least squares).
Homography dlt(const P4& a, const P4& b) {
  Eigen::Matrix<double, 8, 8> A;
  Eigen::Matrix<double, 8, 1> r;
  for (int i = 0; i < 4; ++i) {
    const double x = a[i].x(), y = a[i].y(), u = b[i].x(), v = b[i].y();
    A.row(2 * i) << x, y, 1, 0, 0, 0, -x * u, -y * u;
    A.row(2 * i + 1) << 0, 0, 0, x, y, 1, -x * v, -y * v;
    r(2 * i) = u;
    r(2 * i + 1) = v;
  }
  const Eigen::Matrix<double, 8, 1> h = A.colPivHouseholderQr().solve(r);
  Homography H;
  H << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), 1.0;
  return H;
}

void check_params(int width, int height, const HomographyParams& p) {
  if (width <= 0 || height <= 0)
    fail(ErrorKind::Usage, "gt::sample_homography: image size must be positive, got " +
                               std::to_string(width) + "x" + std::to_string(height));
  auto bad = [](double v, double lo, double hi) { return !(v >= lo && v <= hi); };
  if (bad(p.patch_ratio, 0.01, 1.0))
    fail(ErrorKind::Usage, "gt::sample_homography: patch_ratio must be in (0, 1]");
  if (bad(p.scaling_amplitude, 0, 1) || bad(p.perspective_amplitude_x, 0, 1) ||
      bad(p.perspective_amplitude_y, 0, 1))
    fail(ErrorKind::Usage, "gt::sample_homography: amplitudes must be in [0, 1]");
  if (bad(p.max_angle, 0, std::numbers::pi))
    fail(ErrorKind::Usage, "gt::sample_homography: max_angle must be in [0, pi]");
  if (p.n_scales < 1 || p.n_angles < 1 || p.n_scales > 1000 || p.n_angles > 1000)
    fail(ErrorKind::Usage, "gt::sample_homography: n_scales and n_angles must be in [1, 1000]");
  if (!std::isfinite(p.translation_overflow))
    fail(ErrorKind::Usage, "gt::sample_homography: translation_overflow must be finite");
}

bool inside01(const P4& p) {
  for (const auto& v : p)
    if (v.x() < 0 || v.x() >= 1 || v.y() < 0 || v.y() >= 1) return false;
  return true;
}

}  // namespace

Homography sample_homography(int width, int height, std::mt19937_64& rng, const HomographyParams& p) {
  check_params(width, height, p);
  const double pr = p.patch_ratio, margin = (1 - pr) / 2;
  const P4 pts1{Eigen::Vector2d(margin, margin), Eigen::Vector2d(margin, margin + pr),
                Eigen::Vector2d(margin + pr, margin + pr), Eigen::Vector2d(margin + pr, margin)};
  P4 pts2 = pts1;

  if (p.perspective) {
    double ax = p.perspective_amplitude_x, ay = p.perspective_amplitude_y;
    if (!p.allow_artifacts) ax = std::min(ax, margin), ay = std::min(ay, margin);
    const double pd = std::normal_distribution<double>(0, ay / 2)(rng);
    const double hl = std::normal_distribution<double>(0, ax / 2)(rng);
    const double hr = std::normal_distribution<double>(0, ax / 2)(rng);
    pts2[0] += Eigen::Vector2d(hl, pd);
    pts2[1] += Eigen::Vector2d(hl, -pd);
    pts2[2] += Eigen::Vector2d(hr, pd);
    pts2[3] += Eigen::Vector2d(hr, -pd);
  }
  if (p.scaling) {
    std::vector<P4> cand(std::size_t(p.n_scales) + 1);
    const Eigen::Vector2d c = centroid(pts2);
    std::normal_distribution<double> nd(1.0, p.scaling_amplitude / 2);
    for (std::size_t k = 0; k < cand.size(); ++k) {
      const double s = k == 0 ? 1.0 : nd(rng);
      for (int i = 0; i < 4; ++i) cand[k][i] = (pts2[i] - c) * s + c;
    }
    // QUIRK kept (facts 5.1.3): with artifacts the eligible set is indices 0..n_scales-1.
    std::vector<int> valid;
    for (int k = 0; k < (p.allow_artifacts ? p.n_scales : p.n_scales + 1); ++k)
      if (p.allow_artifacts || inside01(cand[std::size_t(k)])) valid.push_back(k);
    if (valid.empty()) valid.push_back(0);
    pts2 = cand[std::size_t(valid[std::size_t(pick(rng, int(valid.size())))])];
  }
  if (p.translation) {
    Eigen::Vector2d tmin(1e9, 1e9), tmax(1e9, 1e9);
    for (const auto& v : pts2) {
      tmin = tmin.cwiseMin(v);
      tmax = tmax.cwiseMin(Eigen::Vector2d(1, 1) - v);
    }
    if (p.allow_artifacts) tmin.array() += p.translation_overflow, tmax.array() += p.translation_overflow;
    const double tx = uniform(rng, -tmin.x(), tmax.x());
    const double ty = uniform(rng, -tmin.y(), tmax.y());
    for (auto& v : pts2) v += Eigen::Vector2d(tx, ty);
  }
  if (p.rotation) {
    std::vector<double> angles{0.0};
    for (int k = 0; k < p.n_angles; ++k)
      angles.push_back(p.n_angles == 1 ? -p.max_angle
                                       : -p.max_angle + 2 * p.max_angle * k / (p.n_angles - 1));
    const Eigen::Vector2d c = centroid(pts2);
    auto rotated = [&](double a) {
      // Row vector times [[cos, -sin], [sin, cos]]: a rotation by -a (facts 5.1.5).
      P4 r;
      for (int i = 0; i < 4; ++i) {
        const Eigen::Vector2d d = pts2[i] - c;
        r[i] = c + Eigen::Vector2d(d.x() * std::cos(a) + d.y() * std::sin(a),
                                   -d.x() * std::sin(a) + d.y() * std::cos(a));
      }
      return r;
    };
    std::vector<int> valid;
    for (int k = 0; k < (p.allow_artifacts ? p.n_angles : p.n_angles + 1); ++k)
      if (p.allow_artifacts || inside01(rotated(angles[std::size_t(k)]))) valid.push_back(k);
    if (valid.empty()) valid.push_back(0);
    pts2 = rotated(angles[std::size_t(valid[std::size_t(pick(rng, int(valid.size())))])]);
  }
  P4 a = pts1;
  for (int i = 0; i < 4; ++i) {
    a[i] = a[i].cwiseProduct(Eigen::Vector2d(width, height));
    pts2[i] = pts2[i].cwiseProduct(Eigen::Vector2d(width, height));
  }
  return dlt(a, pts2);
}

bool apply(const Homography& H, double x, double y, double& ox, double& oy, double* w_out) {
  const double w = H(2, 0) * x + H(2, 1) * y + H(2, 2);
  if (w_out) *w_out = w;
  if (!(std::abs(w) > 1e-12)) return false;
  ox = (H(0, 0) * x + H(0, 1) * y + H(0, 2)) / w;
  oy = (H(1, 0) * x + H(1, 1) * y + H(1, 2)) / w;
  return std::isfinite(ox) && std::isfinite(oy);
}

Segments warp_segments(const Segments& segs, const Homography& H) {
  Segments out;
  out.reserve(segs.size());
  for (const Segment& s : segs) {
    Segment o;
    double w1 = 0, w2 = 0;
    if (apply(H, s.x1, s.y1, o.x1, o.y1, &w1) && apply(H, s.x2, s.y2, o.x2, o.y2, &w2) &&
        (w1 > 0) == (w2 > 0))
      out.push_back(o);
  }
  return out;
}

namespace {

template <class T>
Image<T> warp_any(ImageView<const T> in, const Homography& H, int out_w, int out_h, Border border, int type) {
  if (in.empty() || out_w <= 0 || out_h <= 0)
    fail(ErrorKind::Usage, "gt::warp_image: empty input or output size");
  const cv::Mat src(in.height, in.width, type, const_cast<T*>(in.data), std::size_t(in.stride) * sizeof(T));
  Image<T> out(out_w, out_h);
  cv::Mat dst(out_h, out_w, type, out.data());
  cv::Mat M(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M.at<double>(r, c) = H(r, c);
  cv::warpPerspective(src, dst, M, dst.size(), cv::INTER_LINEAR,
                      border == Border::Replicate ? cv::BORDER_REPLICATE : cv::BORDER_CONSTANT,
                      cv::Scalar(0));
  return out;
}

}  // namespace

Image<std::uint8_t> warp_image(ImageView<const std::uint8_t> in, const Homography& H, int out_w, int out_h,
                               Border border) {
  return warp_any(in, H, out_w, out_h, border, CV_8UC1);
}
Image<float> warp_image(ImageView<const float> in, const Homography& H, int out_w, int out_h, Border border) {
  return warp_any(in, H, out_w, out_h, border, CV_32FC1);
}

Image<std::uint8_t> warp_valid_mask(int in_w, int in_h, const Homography& H, int out_w, int out_h) {
  const Homography Hi = H.inverse();
  Image<std::uint8_t> m(out_w, out_h, 0);
  for (int y = 0; y < out_h; ++y)
    for (int x = 0; x < out_w; ++x) {
      double sx, sy;
      if (!apply(Hi, x, y, sx, sy)) continue;
      const double rx = std::nearbyint(sx), ry = std::nearbyint(sy);
      m(x, y) = rx >= 0 && rx < in_w && ry >= 0 && ry < in_h;
    }
  return m;
}

WarpedFields warp_fields(ImageView<const float> df, ImageView<const float> af, const Homography& H, int out_w,
                         int out_h, float max_dist) {
  if (df.empty() || df.width != af.width || df.height != af.height)
    fail(ErrorKind::Usage, "gt::warp_fields: DF and AF must be non-empty and of the same size");
  if (!(max_dist > 0)) fail(ErrorKind::Usage, "gt::warp_fields: max_dist must be positive");
  WarpedFields o{Image<float>(out_w, out_h, max_dist), Image<float>(out_w, out_h, 0.0f),
                 Image<std::uint8_t>(out_w, out_h, 0)};
  const Homography Hi = H.inverse();
  const int W = df.width, Hh = df.height;
  for (int y = 0; y < out_h; ++y)
    for (int x = 0; x < out_w; ++x) {
      double sx, sy;
      if (!apply(Hi, x, y, sx, sy)) continue;
      const int nx = int(std::nearbyint(sx)), ny = int(std::nearbyint(sy));
      if (nx < 0 || nx >= W || ny < 0 || ny >= Hh) continue;
      o.valid(x, y) = 1;
      // Jacobian of H at the source point.
      const double w = H(2, 0) * sx + H(2, 1) * sy + H(2, 2);
      const double qx = x, qy = y;
      const double j00 = (H(0, 0) - qx * H(2, 0)) / w, j01 = (H(0, 1) - qx * H(2, 1)) / w;
      const double j10 = (H(1, 0) - qy * H(2, 0)) / w, j11 = (H(1, 1) - qy * H(2, 1)) / w;
      const double a = af(nx, ny);
      const double ux = j00 * std::cos(a) + j01 * std::sin(a), uy = j10 * std::cos(a) + j11 * std::sin(a);
      const double ju = std::hypot(ux, uy);
      o.af(x, y) = angle_mod_pi(std::atan2(uy, ux));
      if (df(nx, ny) >= max_dist || !(ju > 0)) continue;  // unknown distance stays max_dist
      // Bilinear DF with clamped neighbours (border replicate).
      const double fx = std::clamp(sx, 0.0, double(W - 1)), fy = std::clamp(sy, 0.0, double(Hh - 1));
      const int x0 = std::min(int(fx), W - 2 < 0 ? 0 : W - 2),
                y0 = std::min(int(fy), Hh - 2 < 0 ? 0 : Hh - 2);
      const int x1 = std::min(x0 + 1, W - 1), y1 = std::min(y0 + 1, Hh - 1);
      const double tx = fx - x0, ty = fy - y0;
      const double d = (1 - ty) * ((1 - tx) * df(x0, y0) + tx * df(x1, y0)) +
                       ty * ((1 - tx) * df(x0, y1) + tx * df(x1, y1));
      const double s = std::abs(j00 * j11 - j01 * j10) / ju;
      o.df(x, y) = float(std::min(d * s, double(max_dist)));
    }
  return o;
}

}  // namespace dlsd::gt
