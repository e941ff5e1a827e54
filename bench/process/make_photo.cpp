// bench_make_photo SRC W H OUT: SRC resized to W x H (area filter when shrinking, cubic when
// enlarging) and written to OUT (JPEG quality 92 for .jpg). For the whole-process benchmark.
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd/io/codec.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: bench_make_photo SRC W H OUT\n");
    return 1;
  }
  cv::Mat src;
  try {
    src = dlsd::io::codec::read(argv[1], dlsd::io::codec::Read::Unchanged);
  } catch (const dlsd::Error& e) {
    std::fprintf(stderr, "bench_make_photo: %s\n", e.what());
    return 2;
  }
  const int w = std::atoi(argv[2]), h = std::atoi(argv[3]);
  if (w < 1 || h < 1) {
    std::fprintf(stderr, "bench_make_photo: cannot read %s or bad size\n", argv[1]);
    return 2;
  }
  cv::Mat dst;
  const bool shrink = w * h < src.cols * src.rows;
  cv::resize(src, dst, cv::Size(w, h), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_CUBIC);
  try {
    dlsd::io::codec::write(argv[4], dst, 92);
  } catch (const dlsd::Error& e) {
    std::fprintf(stderr, "bench_make_photo: %s\n", e.what());
    return 2;
  }
  return 0;
}
