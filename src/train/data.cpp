#include "data.hpp"

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <set>

#include "dlsd/error.hpp"
#include "dlsd/gt/gt_io.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/train/synthetic.hpp"

namespace fs = std::filesystem;

namespace dlsd::train {
namespace {

bool is_image(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return e == ".jpg" || e == ".jpeg" || e == ".png" || e == ".ppm" || e == ".pgm" || e == ".bmp" ||
         e == ".tif" || e == ".tiff" || e == ".webp";
}

void append(Batch& b, const Example& ex) {
  const auto n = ex.image.size();
  for (std::size_t i = 0; i < n; ++i) {
    b.images.push_back(float(ex.image.data()[i]) / 255.0f);
    b.df.push_back(ex.df.data()[i]);
    b.af.push_back(ex.af.data()[i]);
    b.valid.push_back(float(ex.valid.data()[i]));
  }
  ++b.n;
  b.w = ex.image.width();
  b.h = ex.image.height();
}

}  // namespace

std::vector<Pair> list_pairs(const std::string& images, const std::string& gt) {
  if (!fs::is_directory(images)) fail(ErrorKind::Input, "training images: '" + images + "' is not a folder");
  if (!fs::is_directory(gt)) fail(ErrorKind::Input, "ground truth: '" + gt + "' is not a folder");
  std::vector<Pair> out;
  std::size_t seen = 0;
  for (const auto& e : fs::recursive_directory_iterator(images)) {
    if (!e.is_regular_file() || !is_image(e.path())) continue;
    if (e.path().filename().string().find(".gt.") != std::string::npos) continue;
    ++seen;
    const std::string rel = fs::relative(e.path(), images).string();
    const fs::path g = fs::path(gt) / gt::gt_relative_path(rel);
    if (fs::is_regular_file(g)) out.push_back({e.path().string(), g.string()});
  }
  std::sort(out.begin(), out.end(), [](const Pair& a, const Pair& b) { return a.image < b.image; });
  if (out.empty())
    fail(ErrorKind::Input, "no image under '" + images + "' (" + std::to_string(seen) +
                               " images) has a GT file under '" + gt + "'; run `deeplsd gt` first");
  return out;
}

std::vector<std::string> read_image_list(const std::string& path) {
  std::ifstream in(path);
  if (!in) fail(ErrorKind::Input, "image list '" + path + "' cannot be read");
  std::vector<std::string> out;
  for (std::string line; std::getline(in, line);) {
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    out.push_back(fs::path(line).lexically_normal().generic_string());
  }
  return out;
}

std::size_t exclude_pairs(std::vector<Pair>& pairs, const std::string& images_root,
                          const std::vector<std::string>& list, const std::string& list_name) {
  const std::set<std::string> drop(list.begin(), list.end());
  const std::size_t before = pairs.size();
  std::erase_if(pairs, [&](const Pair& p) {
    return drop.count(fs::relative(p.image, images_root).lexically_normal().generic_string()) > 0;
  });
  const std::size_t dropped = before - pairs.size();
  // A list whose images exist under the root but have no GT (never made for them, as the
  // development split's need not be) drops nothing and is fine; one naming no file there at
  // all was written for another root.
  const bool any_here = std::any_of(list.begin(), list.end(), [&](const std::string& rel) {
    return fs::is_regular_file(fs::path(images_root) / rel);
  });
  if (!list.empty() && dropped == 0 && !any_here)
    fail(ErrorKind::Input, "none of the " + std::to_string(list.size()) + " images of '" + list_name +
                               "' is an image under '" + images_root +
                               "' (its paths are relative to the training pool root)");
  return dropped;
}

Example load_pair(const Pair& p) {
  Example ex;
  ex.image = io::load_gray(p.image);
  const gt::GtFields f = gt::load_gt(p.gt);
  if (f.df.width() != ex.image.width() || f.df.height() != ex.image.height())
    fail(ErrorKind::Input, p.gt + ": size differs from its image " + p.image);
  ex.df = f.df;
  ex.af = f.af;
  ex.valid = Image<std::uint8_t>(ex.image.width(), ex.image.height(), 1);
  return ex;
}

Batch random_batch(const std::vector<Pair>& pairs, int n, const AugmentOptions& opt, std::mt19937_64& rng,
                   double synthetic) {
  Batch b;
  while (b.n < n) {
    // Without the fraction the draws are those of a trainer without synthetic data (resume).
    const bool synth = synthetic > 0 && std::uniform_real_distribution<double>(0, 1)(rng) < synthetic;
    const Example raw =
        synth ? synthetic_scene(int(std::ceil(opt.crop * opt.max_upscale)), opt.max_dist, rng).example
              : load_pair(pairs[rng() % pairs.size()]);
    append(b, make_example(raw.image.view(), raw.df.view(), raw.af.view(), opt, rng));
  }
  return b;
}

std::vector<Batch> validation_batches(const std::vector<Pair>& pairs, int crop, int per_batch) {
  std::vector<Batch> out;
  AugmentOptions opt;
  opt.crop = crop;
  opt.max_upscale = 1.0;
  for (std::size_t i = 0; i < pairs.size(); ++i) {
    const Example raw = load_pair(pairs[i]);
    std::mt19937_64 rng(i);  // a fixed crop per image (seeded by its index)
    Example ex = resize_and_crop(raw.image.view(), raw.df.view(), raw.af.view(), opt, rng);
    if (out.empty() || out.back().n == per_batch) out.emplace_back();
    append(out.back(), ex);
  }
  return out;
}

}  // namespace dlsd::train
