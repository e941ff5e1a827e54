// deeplsd gt INPUT... -o DIR: pseudo ground truth by homography adaptation (docs/gt.md).
// One <relative path>.gt.png per image (16-bit PNG: DF, AF, count, hits; read it with
// dlsd::gt::load_gt). Resumable: images whose GT file exists are skipped (files are written
// atomically, so an interrupted run leaves no partial file under the final name).
#include <atomic>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <thread>

#include "batch.hpp"
#include "command.hpp"
#include "dlsd/error.hpp"
#include "dlsd/gt/gt_io.hpp"
#include "dlsd/gt/ha.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/parallel.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {
namespace {

struct GtArgs {
  std::vector<std::string> inputs;
  std::string out, shard = "0/1", detector = "lsd";
  int num_warps = 100, border_margin = 3, min_counts = 5, threads = 0, parallel_images = 0;
  float max_dist = 16.0f;
  std::uint64_t seed = 0;
  bool viz = false, overwrite = false, flat = false, quiet = false;
};

// Deepest folder containing every file (outputs mirror the paths below it).
fs::path common_root(const std::vector<std::string>& files) {
  fs::path root = fs::absolute(files.front()).lexically_normal().parent_path();
  for (const auto& f : files) {
    const fs::path p = fs::absolute(f).lexically_normal().parent_path();
    while (!root.empty() && std::mismatch(root.begin(), root.end(), p.begin(), p.end()).first != root.end())
      root = root.parent_path();
  }
  return root;
}

// Per-image seed from the file name: independent of the order, of sharding, of the other
// inputs and of how the folder was named on the command line.
std::uint64_t image_seed(std::uint64_t seed, const std::string& rel) {
  std::uint64_t h = 1469598103934665603ull ^ (seed * 0x9E3779B97F4A7C15ull);
  for (unsigned char c : rel) h = (h ^ c) * 1099511628211ull;
  return h;
}

int run(const GtArgs& a) {
  if (a.num_warps < 1 || a.num_warps > 255) fail(ErrorKind::Usage, "--num-warps must be in [1, 255]");
  if (!(a.max_dist > 0 && a.max_dist <= gt::kGtFileMaxDist))
    fail(ErrorKind::Usage, "--max-dist must be in (0, 16] (the file format's range)");
  if (a.threads < 0 || a.parallel_images < 0)
    fail(ErrorKind::Usage, "--threads/--parallel-images must be >= 0");
  if (a.detector != "lsd" && a.detector != "opencv")
    fail(ErrorKind::Usage, "--detector must be lsd or opencv");
  const gt::Detector det = a.detector == "lsd" ? gt::default_detector() : gt::opencv_detector();
  const std::vector<std::string> all = expand_inputs(a.inputs, !a.flat);
  const fs::path root = common_root(all);  // before sharding: the same layout for every shard
  const std::vector<std::string> files = apply_shard(all, parse_shard(a.shard));
  fs::create_directories(a.out);

  std::vector<std::size_t> todo;
  std::vector<std::string> rel(files.size());
  for (std::size_t i = 0; i < files.size(); ++i) {
    rel[i] = fs::absolute(files[i]).lexically_normal().lexically_relative(root).string();
    if (a.overwrite || !fs::exists(fs::path(a.out) / gt::gt_relative_path(rel[i]))) todo.push_back(i);
  }
  const int threads = a.threads > 0 ? a.threads : int(std::max(1u, std::thread::hardware_concurrency()));
  const int images =
      std::max(1, std::min<int>(a.parallel_images > 0 ? a.parallel_images : threads, int(todo.size())));
  if (!a.quiet)
    std::cerr << "deeplsd gt: " << files.size() << " images, " << files.size() - todo.size()
              << " already done; " << a.num_warps << " warps, detector "
              << (a.detector == "lsd" ? gt::default_detector_name() : "opencv") << ", " << images
              << " images at a time on " << threads << " threads\n";

  Progress progress("gt", todo.size(), a.quiet);
  std::mutex mu;
  std::atomic<std::size_t> failed{0};
  // A usage error stops every image (rethrown once the threads are joined); a bad image is skipped.
  parallel_dynamic(int(todo.size()), images, 1, [&](int k) {
    const std::size_t i = todo[std::size_t(k)];
    bool ok = true;
    try {
      const Image<std::uint8_t> img = io::load_gray(files[i]);
      gt::HaOptions o;
      o.num_warps = a.num_warps;
      o.border_margin = a.border_margin;
      o.min_counts = a.min_counts;
      o.max_dist = a.max_dist;
      o.seed = image_seed(a.seed, fs::path(files[i]).filename().string());
      o.threads = std::max(1, threads / images);
      const gt::GtFields f = gt::homography_adaptation(img.view(), det, o);
      const fs::path dst = fs::path(a.out) / gt::gt_relative_path(rel[i]);
      fs::create_directories(dst.parent_path());
      if (a.viz) {
        fs::path v = dst;
        v.replace_extension("").replace_extension(".viz.jpg");
        gt::save_visualization(v.string(), img.view(), f);
      }
      gt::save_gt(dst.string(), f);  // last: its existence marks the image as done
    } catch (const Error& e) {
      if (e.kind() == ErrorKind::Usage) throw;
      std::lock_guard<std::mutex> lock(mu);
      std::cerr << "\ndeeplsd: skipping " << files[i] << ": " << e.what() << "\n";
      ok = false;
      ++failed;
    }
    std::lock_guard<std::mutex> lock(mu);
    progress.tick(1, !ok);
  });
  progress.finish();
  return failed ? int(ErrorKind::Input) : 0;
}

const Register reg{
    "gt", "Pseudo ground truth (DF/AF) by homography adaptation of LSD, for training (docs/gt.md)",
    [](CLI::App& app) -> Runner {
      auto a = std::make_shared<GtArgs>();
      app.add_option("inputs", a->inputs, "images, folders (recursive), glob patterns or list files")
          ->required();
      app.add_option("-o,--output", a->out, "output folder; the inputs' relative paths are mirrored")
          ->required();
      app.add_option("--num-warps", a->num_warps, "homographies per image, identity included")
          ->capture_default_str();
      app.add_option("--seed", a->seed, "random seed (mixed with each image's file name)")
          ->capture_default_str();
      app.add_option("--border-margin", a->border_margin, "erosion of each warp's valid mask, px")
          ->capture_default_str();
      app.add_option("--min-counts", a->min_counts, "hits > min_counts marks line pixels (viz only)")
          ->capture_default_str();
      app.add_option("--max-dist", a->max_dist, "DF computed up to this distance, px (<= 16)")
          ->capture_default_str();
      app.add_option("--detector", a->detector, "lsd (pytlsd variant, default) | opencv")
          ->capture_default_str();
      app.add_option("--threads", a->threads, "threads in total (0 = all cores)")->capture_default_str();
      app.add_option("--parallel-images", a->parallel_images, "images processed at once (0 = one per thread)")
          ->capture_default_str();
      app.add_flag("--viz", a->viz, "also write <name>.viz.jpg: image | DF | AF | count");
      app.add_flag("--overwrite", a->overwrite, "recompute images whose GT file exists (default: skip them)");
      app.add_option("--shard", a->shard,
                     "process the I-th of N deterministic parts, e.g. 3/8; auto = from a Slurm array or "
                     "Kubernetes Indexed Job")
          ->capture_default_str();
      app.add_flag("--flat", a->flat, "do not descend into sub-folders");
      app.add_flag("-q,--quiet", a->quiet, "no progress or information lines on stderr (errors stay)");
      return [a]() { return run(*a); };
    }};

}  // namespace
}  // namespace dlsd::cli
