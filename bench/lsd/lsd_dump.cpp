// lsd_dump OUT.txt [SHARED_DATA]: every field of every detection (hex floats, so bit for bit)
// of the LSD 1.6 and pytlsd classic variants on all images behind ../shared/data/lsd-reference and the 8
// benchmark images, and of the external-gradient mode (grad_nfa off and on) on its PFM fields. Used to check
// that a speed change leaves the output unchanged: diff the dumps of two builds. Not a test.
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "dlsd/error.hpp"
#include "dlsd/io/codec.hpp"
#include "dlsd/io/pfm.hpp"
#include "dlsd/lsd/lsd.hpp"

namespace fs = std::filesystem;

namespace {

dlsd::Image<float> gray(const cv::Mat& m) {
  dlsd::Image<float> f(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) f(x, y) = float(m.at<std::uint8_t>(y, x));
  return f;
}

void dump(std::FILE* out, const std::string& label, const dlsd::lsd::Result& r) {
  std::fprintf(out, "%s %zu\n", label.c_str(), r.lines.size());
  for (const auto& d : r.lines)
    std::fprintf(out, "%a %a %a %a %a %a %a\n", d.seg.x1, d.seg.y1, d.seg.x2, d.seg.y2, d.width, d.p,
                 d.log_nfa);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: lsd_dump OUT.txt [SHARED_DATA]\n");
    return 1;
  }
  const std::string data = argc > 2 ? argv[2] : std::string(DLSD_BENCH_SOURCE_DIR) + "/../shared/data";
  std::vector<std::string> images;
  for (const std::string& d : {data + "/samples", data + "/yorkurban-val/images"})
    for (const auto& e : fs::directory_iterator(d))
      if (e.path().extension() == ".jpg" || e.path().extension() == ".png")
        images.push_back(e.path().string());
  std::sort(images.begin(), images.end());
  // The benchmark's images (bench_lsd's default: the first 8 Strecha images, 1536x1024).
  std::vector<std::string> strecha;
  if (fs::is_directory(data + "/train/strecha"))
    for (const auto& e : fs::recursive_directory_iterator(data + "/train/strecha"))
      if (e.path().extension() == ".jpg") strecha.push_back(e.path().string());
  std::sort(strecha.begin(), strecha.end());
  if (strecha.size() > 8) strecha.resize(8);
  images.insert(images.end(), strecha.begin(), strecha.end());
  std::FILE* out = std::fopen(argv[1], "w");
  if (!out) return 2;
  for (const std::string& p : images) {
    cv::Mat m;
    try {
      m = dlsd::io::codec::read(p, dlsd::io::codec::Read::Gray);
    } catch (const dlsd::Error&) {
      continue;
    }
    const dlsd::Image<float> f = gray(m);
    const std::string name = fs::path(p).stem().string();
    dump(out, name + " ipol", dlsd::lsd::detect(f.view()));
    dlsd::lsd::Options py = dlsd::lsd::pytlsd_options();
    py.coords = dlsd::lsd::Coords::Pytlsd;  // pytlsd's own numbers, as dumps made before the default became
                                            // PixelCenter
    dump(out, name + " pytlsd", dlsd::lsd::detect(f.view(), py));
    const std::string g = data + "/lsd-reference/pytlsd-gradient/" + name;
    if (fs::exists(g + ".gradnorm.pfm.gz")) {
      const dlsd::Image<float> mag = dlsd::io::read_pfm(g + ".gradnorm.pfm.gz");
      const dlsd::Image<float> ang = dlsd::io::read_pfm(g + ".gradangle.pfm.gz");
      for (const bool gnfa : {false, true})
        dump(out, name + (gnfa ? " field+gnfa" : " field"),
             dlsd::lsd::detect(f.view(), dlsd::lsd::GradientField{mag.view(), ang.view()},
                               dlsd::lsd::pytlsd_options(gnfa)));
    }
  }
  std::fclose(out);
  return 0;
}
