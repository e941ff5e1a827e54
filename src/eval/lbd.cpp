#include "dlsd/eval/lbd.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/line_descriptor.hpp>
#include <string>

#include "dlsd/error.hpp"

namespace dlsd::eval {
namespace cvld = cv::line_descriptor;

LineDescriptors lbd_describe(ImageView<const std::uint8_t> image, const Segments& segs) {
  if (image.empty()) fail(ErrorKind::Usage, "lbd_describe: empty image");
  LineDescriptors out;
  if (segs.empty()) return out;
  const cv::Mat img(image.height, image.width, CV_8UC1, const_cast<std::uint8_t*>(image.data),
                    std::size_t(image.stride));
  std::vector<cvld::KeyLine> kls;
  kls.reserve(segs.size());
  const double maxdim = std::max(image.width, image.height);
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    if (!std::isfinite(s.x1) || !std::isfinite(s.y1) || !std::isfinite(s.x2) || !std::isfinite(s.y2))
      fail(ErrorKind::Input, "lbd_describe: segment " + std::to_string(i) + " has non-finite coordinates");
    cvld::KeyLine kl;
    // Endpoints clamped into the image: the descriptor's bands are sampled around the line.
    auto cx = [&](double x) { return float(std::clamp(x, 0.0, image.width - 1.0)); };
    auto cy = [&](double y) { return float(std::clamp(y, 0.0, image.height - 1.0)); };
    kl.startPointX = kl.sPointInOctaveX = cx(s.x1);
    kl.startPointY = kl.sPointInOctaveY = cy(s.y1);
    kl.endPointX = kl.ePointInOctaveX = cx(s.x2);
    kl.endPointY = kl.ePointInOctaveY = cy(s.y2);
    const double dx = kl.endPointX - kl.startPointX, dy = kl.endPointY - kl.startPointY;
    kl.lineLength = float(std::hypot(dx, dy));
    kl.angle = float(std::atan2(dy, dx));
    kl.class_id = int(i);
    kl.octave = 0;
    kl.pt = cv::Point2f(float(0.5 * (kl.startPointX + kl.endPointX)),
                        float(0.5 * (kl.startPointY + kl.endPointY)));
    kl.response = float(kl.lineLength / maxdim);
    kl.size = float(std::abs(dx * dy));
    kl.numOfPixels = int(std::max(std::abs(dx), std::abs(dy))) + 1;
    kls.push_back(kl);
  }
  cv::Mat desc;
  cvld::BinaryDescriptor::createBinaryDescriptor()->compute(img, kls, desc);
  if (desc.rows != int(segs.size()) || desc.cols != 32 || desc.type() != CV_8UC1)
    fail(ErrorKind::Internal, "lbd_describe: BinaryDescriptor returned " + std::to_string(desc.rows) + "x" +
                                  std::to_string(desc.cols) + " for " + std::to_string(segs.size()) +
                                  " lines");
  out.rows.resize(segs.size());
  // Rows follow class_id order (compute() may reorder keylines).
  for (int r = 0; r < desc.rows; ++r) {
    const int id = kls[std::size_t(r)].class_id;
    std::copy_n(desc.ptr<std::uint8_t>(r), 32, out.rows[std::size_t(id)].begin());
  }
  return out;
}

namespace {
int hamming(const std::array<std::uint8_t, 32>& a, const std::array<std::uint8_t, 32>& b) {
  int d = 0;
  for (std::size_t i = 0; i < 32; ++i) d += std::popcount(unsigned(a[i] ^ b[i]));
  return d;
}
std::vector<int> nearest(const LineDescriptors& from, const LineDescriptors& to) {
  std::vector<int> nn(from.rows.size(), -1);
  for (std::size_t i = 0; i < from.rows.size(); ++i) {
    int best = 1 << 30;
    for (std::size_t j = 0; j < to.rows.size(); ++j) {
      const int d = hamming(from.rows[i], to.rows[j]);
      if (d < best) best = d, nn[i] = int(j);
    }
  }
  return nn;
}
}  // namespace

std::vector<std::pair<int, int>> match_descriptors(const LineDescriptors& a, const LineDescriptors& b,
                                                   int max_distance) {
  const std::vector<int> ab = nearest(a, b), ba = nearest(b, a);
  std::vector<std::pair<int, int>> m;
  for (std::size_t i = 0; i < ab.size(); ++i) {
    const int j = ab[i];
    if (j >= 0 && ba[std::size_t(j)] == int(i) && hamming(a.rows[i], b.rows[std::size_t(j)]) <= max_distance)
      m.emplace_back(int(i), j);
  }
  return m;
}

}  // namespace dlsd::eval
