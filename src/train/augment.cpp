#include "dlsd/io/codec.hpp"
#include "dlsd/train/augment.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>

#include "dlsd/error.hpp"
#include "dlsd/gt/homography.hpp"

namespace dlsd::train {
namespace {

template <class T>
cv::Mat wrap(ImageView<const T> v, int type) {
  return cv::Mat(v.height, v.width, type, const_cast<T*>(v.data), std::size_t(v.stride) * sizeof(T));
}
template <class T>
cv::Mat wrap(Image<T>& v, int type) {
  return cv::Mat(v.height(), v.width(), type, v.data());
}
template <class T>
Image<T> to_image(const cv::Mat& m) {
  Image<T> out(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y) std::copy_n(m.ptr<T>(y), m.cols, out.data() + std::size_t(y) * m.cols);
  return out;
}

double uniform(std::mt19937_64& rng, double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); }

// --- the reference's primitives (facts 6.2.2), on float images in [0, 255] ---
void brightness(cv::Mat& f, std::mt19937_64& rng) { f *= uniform(rng, 0.5, 1.5); }
void contrast(cv::Mat& f, std::mt19937_64& rng) {
  const double s = uniform(rng, 0.5, 1.5), m = cv::mean(f)[0];
  f = (f - m) * s + m;
}
void gaussian_noise(cv::Mat& f, std::mt19937_64& rng) {
  cv::Mat n(f.size(), CV_32F);
  cv::RNG cvr(rng());
  cvr.fill(n, cv::RNG::NORMAL, 0, uniform(rng, 5, 95));
  f += n;
}
void speckle(cv::Mat& f, std::mt19937_64& rng) {
  const double p = uniform(rng, 0, 0.01);
  cv::Mat u(f.size(), CV_32F);
  cv::RNG cvr(rng());
  cvr.fill(u, cv::RNG::UNIFORM, 0, 1);
  f.setTo(0, u <= p);
  f.setTo(255, u >= 1 - p);
}
void shade(cv::Mat& f, std::mt19937_64& rng) {
  cv::Mat mask = cv::Mat::zeros(f.size(), CV_32F);
  const double m = std::min(f.rows, f.cols) / 4.0;
  for (int i = 0; i < 20; ++i) {
    const cv::Point c(int(uniform(rng, 0, f.cols)), int(uniform(rng, 0, f.rows)));
    const cv::Size ax(int(std::max(uniform(rng, 0, 1) * m, m / 5)), int(std::max(uniform(rng, 0, 1) * m, m / 5)));
    cv::ellipse(mask, c, ax, uniform(rng, 0, 90), 0, 360, cv::Scalar(255), -1);
  }
  const double transparency = uniform(rng, -0.8, 0.8);
  int k = int(uniform(rng, 100, 150)) | 1;
  cv::GaussianBlur(mask, mask, cv::Size(k, k), 0);
  f = f.mul(1.0 - transparency * mask / 255.0);
}
void motion_blur(cv::Mat& f, std::mt19937_64& rng) {
  const int k = (rng() & 1) ? 3 : 1;
  if (k == 1) return;
  cv::Mat kern = cv::Mat::zeros(k, k, CV_32F);
  switch (rng() % 4) {
    case 0: kern.row(k / 2).setTo(1); break;                                  // horizontal
    case 1: kern.col(k / 2).setTo(1); break;                                  // vertical
    case 2: for (int i = 0; i < k; ++i) kern.at<float>(i, i) = 1; break;      // diagonal down
    default: for (int i = 0; i < k; ++i) kern.at<float>(k - 1 - i, i) = 1; break;  // diagonal up
  }
  // x Gaussian of variance k^2 / 16 around the centre, normalized.
  const double var = k * k / 16.0;
  for (int y = 0; y < k; ++y)
    for (int x = 0; x < k; ++x)
      kern.at<float>(y, x) *= float(std::exp(-((x - k / 2) * (x - k / 2) + (y - k / 2) * (y - k / 2)) / (2 * var)));
  kern /= cv::sum(kern)[0];
  cv::filter2D(f, f, -1, kern);
}

// --- extras for the dark / noisy setting the quality gate uses ---
void gamma_dark(cv::Mat& f, std::mt19937_64& rng) {
  const double gain = uniform(rng, 0.1, 1.0), gamma = uniform(rng, 0.7, 2.0);
  cv::Mat n = f / 255.0;
  cv::max(n, 0.0, n);
  cv::pow(n, gamma, n);
  f = n * (255.0 * gain);
}
void poisson_noise(cv::Mat& f, std::mt19937_64& rng) {
  const double photons = uniform(rng, 5, 60);  // photons at full white
  for (int y = 0; y < f.rows; ++y)
    for (int x = 0; x < f.cols; ++x) {
      float& v = f.at<float>(y, x);
      const double lam = std::max(0.0, double(v)) / 255.0 * photons;
      v = float(std::poisson_distribution<int>(lam)(rng) * 255.0 / photons);
    }
}
void jpeg(cv::Mat& f, std::mt19937_64& rng) {
  cv::Mat u8, dec;
  f.convertTo(u8, CV_8U);
  dec = io::codec::jpeg_roundtrip(u8, int(uniform(rng, 20, 90)));
  dec.convertTo(f, CV_32F);
}

}  // namespace

Example resize_and_crop(ImageView<const std::uint8_t> image, ImageView<const float> df, ImageView<const float> af,
                        const AugmentOptions& opt, std::mt19937_64& rng) {
  if (image.empty() || df.width != image.width || df.height != image.height || af.width != image.width ||
      af.height != image.height)
    fail(ErrorKind::Input, "training example: image and ground-truth sizes differ");
  if (opt.crop < 16) fail(ErrorKind::Usage, "crop must be >= 16");
  const double s = double(opt.crop) / std::min(image.width, image.height) * uniform(rng, 1.0, opt.max_upscale);
  const int w = std::max(opt.crop, int(std::lround(image.width * s))), h = std::max(opt.crop, int(std::lround(image.height * s)));
  const int interp = s < 1 ? cv::INTER_AREA : cv::INTER_LINEAR;
  cv::Mat im, d, a;
  cv::resize(wrap(image, CV_8UC1), im, cv::Size(w, h), 0, 0, interp);
  cv::resize(wrap(df, CV_32FC1), d, cv::Size(w, h), 0, 0, interp);
  cv::resize(wrap(af, CV_32FC1), a, cv::Size(w, h), 0, 0, cv::INTER_NEAREST);
  d = cv::min(d * s, opt.max_dist);  // distances scale with the image
  const int x0 = int(rng() % unsigned(w - opt.crop + 1)), y0 = int(rng() % unsigned(h - opt.crop + 1));
  const cv::Rect roi(x0, y0, opt.crop, opt.crop);
  Example ex;
  ex.image = to_image<std::uint8_t>(im(roi));
  ex.df = to_image<float>(d(roi));
  ex.af = to_image<float>(a(roi));
  ex.valid = Image<std::uint8_t>(opt.crop, opt.crop, 1);
  return ex;
}

void homographic_augment(Example& ex, const AugmentOptions& opt, std::mt19937_64& rng) {
  const int n = opt.crop;
  const gt::Homography H = gt::sample_homography(n, n, rng);
  ex.image = gt::warp_image(ex.image.view(), H, n, n, gt::Border::Zero);
  gt::WarpedFields wf = gt::warp_fields(ex.df.view(), ex.af.view(), H, n, n, opt.max_dist);
  ex.df = std::move(wf.df);
  ex.af = std::move(wf.af);
  for (std::size_t i = 0; i < ex.valid.size(); ++i) ex.valid.data()[i] = wf.valid.data()[i];
}

void photometric_augment(Image<std::uint8_t>& img, const AugmentOptions& opt, std::mt19937_64& rng) {
  using Prim = void (*)(cv::Mat&, std::mt19937_64&);
  std::vector<Prim> prims{brightness, contrast, speckle, gaussian_noise, shade, motion_blur};
  if (opt.extra_dark_noise) prims.insert(prims.end(), {gamma_dark, poisson_noise, jpeg});
  std::shuffle(prims.begin(), prims.end(), rng);
  const int n = int(rng() % unsigned(std::min<int>(opt.max_primitives, int(prims.size())) + 1));
  cv::Mat f;
  wrap(img, CV_8UC1).convertTo(f, CV_32F);
  for (int i = 0; i < n; ++i) {
    prims[std::size_t(i)](f, rng);
    f = cv::min(cv::max(f, 0.0), 255.0);
  }
  cv::Mat u8;
  f.convertTo(u8, CV_8U);  // rounds; the reference truncates in places, immaterial for training
  img = to_image<std::uint8_t>(u8);
}

Example make_example(ImageView<const std::uint8_t> image, ImageView<const float> df, ImageView<const float> af,
                     const AugmentOptions& opt, std::mt19937_64& rng) {
  Example ex = resize_and_crop(image, df, af, opt, rng);
  if (opt.homographic) homographic_augment(ex, opt, rng);
  if (opt.photometric) photometric_augment(ex.image, opt, rng);
  return ex;
}

}  // namespace dlsd::train
