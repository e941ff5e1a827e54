// deeplsd eval INPUT... [-o OUT]: the paper's line-detection and VP metrics for several detectors
// side by side (docs/eval.md). Each INPUT is a folder:
//   - York Urban layout (images/, gt/, camera.txt): synthetic pairs on its images + VP metrics;
//   - HPatches layout (<seq>/1.ppm, <seq>/H_1_k): real pairs (1, k);
//   - any other folder of images: synthetic pairs (seeded random homography + photometric variant).
// Output: Markdown tables (stdout and OUT/eval.md), OUT/eval.json, OUT/*.png plots.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "batch.hpp"
#include "command.hpp"
#include "dlsd/detector/detector.hpp"
#include "dlsd/error.hpp"
#include "dlsd/eval/report.hpp"
#include "dlsd/eval/runner.hpp"
#include "dlsd/io/image_io.hpp"
#include "vulkan_options.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {
namespace {

struct EvalArgs {
  std::vector<std::string> inputs, lines_dirs;
  std::string out, detectors = "opencv-lsd,lsd", variants = "clean,illumination,dark-noisy",
                   protocol = "auto";
  std::string export_pairs, device = "auto", precision = "auto", weights, hest = "both";
  std::uint64_t seed = 0;
  eval::VpSearch vp;
  int max_images = 0, hpatches_max_side = 1200, threads = 0;
  bool no_vp = false, overwrite = false, quiet = false, per_pair = true;
};

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

// One DeepLSD configuration of the eval registry; the defaults are `deeplsd detect`'s.
struct DeepLsdVariant {
  const char *name, *help;
  bool refine = false, df_fit = true, multiscale = false, grad_fit = true, grad_nfa = true;
  bool reference = false;  // use_reference_pipeline(), over the fit, blur, threshold and filter fields
  bool filter_image_angle = detector::LineOptions{}.filter_image_angle;
  bool faint_edges = false;
  double nfa_sigma = detector::LineOptions{}.nfa_sigma;
  double grad_thresh = detector::LineOptions{}.grad_thresh;
  double grad_fit_sigma = DetectorOptions{}.grad_fit_sigma;
};

// The network's fields of the latest images, shared by the DeepLSD variants: they differ only
// after the network (lines, fits, refinement), and the runner asks every detector for a pair's
// two images before moving on, so each image runs the network once, not once per variant.
// Fields depend on the pixels and on multiscale (device, weights and precision are the same for
// every variant of one run); an entry is reused only for the very same pixels.
class SharedFields {
 public:
  DetectResult fields(Detector& det, ImageView<const std::uint8_t> g, bool multiscale) {
    for (const Entry& e : entries_)
      if (e.multiscale == multiscale && same_pixels(e.image.view(), g)) return e.r;
    Image<std::uint8_t> copy(g.width, g.height);
    for (int y = 0; y < g.height; ++y) std::copy_n(g.row(y), g.width, copy.data() + std::size_t(y) * g.width);
    if (entries_.size() == kKeep) entries_.erase(entries_.begin());
    entries_.push_back({multiscale, std::move(copy), det.fields(g)});
    return entries_.back().r;
  }

 private:
  static constexpr std::size_t kKeep = 4;  // a pair's two images, with and without multiscale
  struct Entry {
    bool multiscale;
    Image<std::uint8_t> image;
    DetectResult r;
  };
  static bool same_pixels(ImageView<const std::uint8_t> a, ImageView<const std::uint8_t> b) {
    if (a.width != b.width || a.height != b.height) return false;
    for (int y = 0; y < a.height; ++y)
      if (!std::equal(a.row(y), a.row(y) + a.width, b.row(y))) return false;
    return true;
  }
  std::vector<Entry> entries_;
};

std::shared_ptr<Detector> make_deeplsd(const EvalArgs& a, const DeepLsdVariant& v) {
  DetectorOptions o;
  o.lines.grad_nfa = v.grad_nfa;
  o.lines.nfa_sigma = v.nfa_sigma;
  o.lines.grad_thresh = v.grad_thresh;
  o.lines.filter_image_angle = v.filter_image_angle;
  o.lines.faint_edges = v.faint_edges;
  o.df_fit = v.df_fit;
  o.grad_fit = v.grad_fit;
  o.grad_fit_sigma = v.grad_fit_sigma;
  o.multiscale = v.multiscale;
  o.device = a.device;
  o.threads = a.threads;
  o.precision = a.precision;
  o.tuning_cache = tuning_cache_dir();
  o.weights = a.weights;
  o.refine = v.refine;  // the Detector's own --refine path (paper lambdas, VPs)
  if (v.reference) use_reference_pipeline(o);
  return std::make_shared<Detector>(o);
}

// Detectors of the application: the built-in ones plus DeepLSD when the facade is built. One
// line per detector. The facade reports pixel-centre coordinates, as the metrics expect.
eval::DetectorRegistry make_registry(const EvalArgs& a) {
  eval::DetectorRegistry reg;
  // The -nofit variants are the reference pipeline exactly (use_reference_pipeline: raw-image
  // NFA, grad_thresh 3, no fits, the AF-only filter); -dfonly stops after the DF fit; -rawnfa
  // and -gt3 change one default back to the reference's (the NFA image, the gradient threshold).
  DetectorOptions reference;
  use_reference_pipeline(reference);
  const double ref_thresh = reference.lines.grad_thresh;  // -gt3: the preset's, one number
  const DeepLsdVariant variants[] = {
      {.name = "deeplsd", .help = "DeepLSD (this project; --device, --weights)"},
      {.name = "deeplsd-refine",
       .help = "DeepLSD + line/VP refinement (deeplsd detect --refine)",
       .refine = true},
      {.name = "deeplsd-dfonly",
       .help = "DeepLSD with the DF fit but no gradient fit (--no-grad-fit)",
       .grad_fit = false},
      {.name = "deeplsd-refine-dfonly",
       .help = "DeepLSD + refinement, DF fit, no gradient fit",
       .refine = true,
       .grad_fit = false},
      {.name = "deeplsd-rawnfa",
       .help = "DeepLSD validating on the raw image gradient (deeplsd detect --nfa-sigma 0)",
       .nfa_sigma = 0.0},
      {.name = "deeplsd-gt3",
       .help = "DeepLSD with the reference's gradient threshold (deeplsd detect --grad-thresh 3)",
       .grad_thresh = ref_thresh},
      {.name = "deeplsd-nofit",
       .help = "the reference pipeline on DeepLSD's fields (deeplsd detect --reference-pipeline)",
       .reference = true},
      {.name = "deeplsd-refine-nofit",
       .help = "the reference pipeline with refinement (deeplsd detect --reference-pipeline --refine)",
       .refine = true,
       .reference = true},
      {.name = "deeplsd-ms",
       .help = "DeepLSD on fields fused over scales 1 and 1.5 (deeplsd detect --multiscale)",
       .multiscale = true},
      {.name = "deeplsd-ms-refine",
       .help = "DeepLSD --multiscale --refine",
       .refine = true,
       .multiscale = true},
      {.name = "deeplsd-nognfa",
       .help = "DeepLSD validating segments on the fields only (deeplsd detect --no-grad-nfa)",
       .grad_nfa = false},
      {.name = "deeplsd-refine-nognfa",
       .help = "DeepLSD --no-grad-nfa --refine",
       .refine = true,
       .grad_nfa = false},
      {.name = "deeplsd-faint",
       .help = "DeepLSD validating faint edges (deeplsd detect --faint-edges)",
       .faint_edges = true},
      {.name = "deeplsd-affilter",
       .help = "DeepLSD with the reference's DF/AF filter (the AF alone tests directions)",
       .filter_image_angle = false},
      // One blur per image instead of two (issue 22): the gradient fit on the validation's blur,
      // or the validation on the fit's.
      {.name = "deeplsd-fit08",
       .help = "DeepLSD with the gradient fit on the 0.8 px validation blur (--grad-fit-sigma 0.8)",
       .grad_fit_sigma = detector::LineOptions{}.nfa_sigma},
      {.name = "deeplsd-nfa07",
       .help = "DeepLSD validating on the 0.7 px fit blur (--nfa-sigma 0.7)",
       .nfa_sigma = DetectorOptions{}.grad_fit_sigma},
  };
  auto shared = std::make_shared<SharedFields>();
  for (const auto& v : variants)
    reg.add(v.name, v.help, [a, v, shared] {
      auto det = make_deeplsd(a, v);
      return eval::NamedDetector{
          v.name, [det, shared, ms = v.multiscale](ImageView<const std::uint8_t> g, const std::string&) {
            DetectResult r = shared->fields(*det, g, ms);
            det->lines(g, r);
            return r.lines;
          }};
    });
  return reg;
}

std::vector<eval::NamedDetector> make_detectors(const EvalArgs& a) {
  const eval::DetectorRegistry reg = make_registry(a);
  std::vector<eval::NamedDetector> dets;
  for (const std::string& n : split(a.detectors)) {
    // Our LSD is optional at build time: skip it with a note rather than fail the default list.
    if ((n == "lsd" || n == "lsd-pytlsd") && !reg.has(n)) {
      std::cerr << "deeplsd eval: note: '" << n << "' is not built (no src/lsd); skipped\n";
      continue;
    }
    dets.push_back(reg.make(n));
  }
  for (const std::string& spec : a.lines_dirs) {
    const auto eq = spec.find('=');
    if (eq == std::string::npos || eq == 0)
      fail(ErrorKind::Usage, "--lines wants NAME=DIR (got '" + spec + "')");
    dets.push_back(eval::lines_from_files(spec.substr(0, eq), spec.substr(eq + 1)));
  }
  if (dets.empty()) fail(ErrorKind::Usage, "no detector selected (--detectors, --lines)");
  return dets;
}

void check_writable(const std::string& path, bool overwrite) {
  if (!overwrite && fs::exists(path))
    fail(ErrorKind::Usage, "'" + path + "' exists; pass --overwrite to replace it");
}

void export_pairs(const std::vector<eval::PairSpec>& pairs, const std::string& dir, bool overwrite,
                  bool quiet) {
  fs::create_directories(dir);
  Progress progress("export pairs", pairs.size(), quiet);
  for (const eval::PairSpec& s : pairs) {
    const eval::EvalPair p = eval::load_pair(s);
    const std::string base = dir + "/" + p.name;
    for (int k = 0; k < 2; ++k) {
      const std::string path = base + "_" + std::to_string(k) + ".png";
      check_writable(path, overwrite);
      const auto& img = k == 0 ? p.img0 : p.img1;
      io::save_image(path, img.data(), img.width(), img.height(), 1);
    }
    check_writable(base + "_H.txt", overwrite);
    std::ofstream f(base + "_H.txt");
    f.precision(17);
    for (int r = 0; r < 3; ++r) f << p.H(r, 0) << ' ' << p.H(r, 1) << ' ' << p.H(r, 2) << '\n';
    progress.tick();
  }
  progress.finish();
}

std::string safe(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return s;
}

int run(const EvalArgs& a) {
  const std::vector<eval::NamedDetector> dets = make_detectors(a);
  std::vector<eval::Photometric> variants;
  // "none": no synthetic pairs, only the VP metrics of York Urban layouts.
  if (a.variants != "none")
    for (const std::string& v : split(a.variants)) variants.push_back(eval::parse_photometric(v));
  if (variants.empty() && a.variants != "none") fail(ErrorKind::Usage, "--variants is empty");
  if (a.protocol != "auto" && a.protocol != "synthetic" && a.protocol != "hpatches" &&
      a.protocol != "york-urban")
    fail(ErrorKind::Usage,
         "--protocol must be auto, synthetic, hpatches or york-urban (got '" + a.protocol + "')");
  if (a.max_images < 0) fail(ErrorKind::Usage, "--max-images must be >= 0");
  eval::RunOptions opt;
  if (a.hest != "none" && a.hest != "ref" && a.hest != "image1" && a.hest != "both")
    fail(ErrorKind::Usage, "--hest must be none, ref, image1 or both (got '" + a.hest + "')");
  opt.h_estimation = a.hest == "ref" || a.hest == "both";
  opt.h_estimation_image1 = a.hest == "image1" || a.hest == "both";
  opt.ransac.seed = a.seed;
  if (!a.out.empty()) {
    for (const char* f : {"/eval.md", "/eval.json"}) check_writable(a.out + f, a.overwrite);
    fs::create_directories(a.out);
  }
  std::string md = "# deeplsd eval (seed " + std::to_string(a.seed) + ")\n\n";
  nlohmann::json js;
  js["seed"] = a.seed;
  std::vector<std::string> pngs;
  for (const std::string& input : a.inputs) {
    // A list file (one image path a line, relative to its folder: bench/dev/run.sh) is a
    // synthetic-pairs dataset named after the file's stem.
    const bool list = fs::is_regular_file(input) && !is_image_path(input);
    if (!list && !fs::is_directory(input))
      fail(ErrorKind::Input, "eval input must be a folder or an image list file: " + input);
    const std::string dataset = list ? fs::path(input).stem().string()
                                : fs::path(input).lexically_normal().filename().string().empty()
                                    ? fs::path(input).lexically_normal().parent_path().filename().string()
                                    : fs::path(input).lexically_normal().filename().string();
    const bool york =
        !list && (a.protocol == "york-urban" || (a.protocol == "auto" && eval::is_york_urban_layout(input)));
    const bool hp = !list && !york &&
                    (a.protocol == "hpatches" || (a.protocol == "auto" && eval::is_hpatches_layout(input)));
    std::vector<std::vector<eval::PairSpec>> groups;
    if (hp) {
      auto pairs = eval::hpatches_pairs(input, a.hpatches_max_side);
      if (a.max_images > 0 && pairs.size() > std::size_t(a.max_images))
        pairs.resize(std::size_t(a.max_images));
      groups.push_back(pairs);
    } else {
      auto images = list ? expand_inputs({input}) : eval::list_images(york ? input + "/images" : input);
      if (a.max_images > 0 && images.size() > std::size_t(a.max_images))
        images.resize(std::size_t(a.max_images));
      if (images.empty()) fail(ErrorKind::Input, "no images in " + input);
      for (eval::Photometric v : variants) groups.push_back(eval::synthetic_pairs(images, {v}, a.seed));
    }
    for (const auto& pairs : groups) {
      if (!a.export_pairs.empty()) {
        export_pairs(pairs, a.export_pairs + "/" + safe(dataset), a.overwrite, a.quiet);
        continue;
      }
      const std::string variant = hp ? "hpatches" : eval::to_string(pairs.front().variant);
      Progress progress("eval " + dataset + "/" + variant, pairs.size(), a.quiet);
      eval::ProtocolRun r = eval::run_pairs(dataset, pairs, dets, opt, [&] { progress.tick(); });
      progress.finish();
      if (hp) r.variant = "real pairs";
      md += eval::markdown_table(r) + "\n";
      js["line_detection"].push_back(eval::to_json(r, a.per_pair));
      if (!a.out.empty()) {
        const std::string png = a.out + "/rep_" + safe(dataset) + "_" + safe(variant) + ".png";
        check_writable(png, a.overwrite);
        eval::plot_repeatability(r, png);
        pngs.push_back(png);
      }
    }
    if (york && !a.no_vp && a.export_pairs.empty()) {
      eval::VpSearch search = a.vp;
      search.seed = a.seed;  // --seed seeds the VP RANSAC too
      const eval::VpEstimator est = eval::default_vp_estimator(search);
      if (!est) {
        std::cerr << "deeplsd eval: note: VP metrics need the refine module (not built); skipped\n";
        continue;
      }
      eval::YorkUrbanSet set = eval::load_york_urban(input);
      if (a.max_images > 0 && set.images.size() > std::size_t(a.max_images))
        set.images.resize(std::size_t(a.max_images));
      Progress progress("eval " + dataset + "/vp", set.images.size(), a.quiet);
      const auto vp = eval::run_vp(set, dets, est, [&] { progress.tick(); });
      progress.finish();
      md += eval::markdown_vp_table(vp) + "\n";
      js["vp"][dataset] = eval::to_json(vp);
      if (!a.out.empty()) {
        const std::string png = a.out + "/vp_consistency_" + safe(dataset) + ".png";
        check_writable(png, a.overwrite);
        eval::plot_vp_consistency(vp, png);
        pngs.push_back(png);
      }
    }
  }
  if (!a.export_pairs.empty()) return 0;
  std::cout << md;
  if (!a.out.empty()) {
    std::ofstream(a.out + "/eval.md") << md;
    std::ofstream(a.out + "/eval.json") << js.dump(1) << '\n';
    if (!a.quiet) {
      std::cerr << "deeplsd eval: wrote " << a.out << "/eval.md, eval.json";
      for (const auto& p : pngs) std::cerr << ", " << fs::path(p).filename().string();
      std::cerr << '\n';
    }
  }
  return 0;
}

const Register reg{
    "eval", "paper metrics (repeatability, localization, H estimation, VPs) for detectors side by side",
    [](CLI::App& app) -> Runner {
      auto a = std::make_shared<EvalArgs>();
      app.add_option("inputs", a->inputs,
                     "image folders (York Urban / HPatches layouts detected) or image list files")
          ->required();
      app.add_option("-o,--output,--out", a->out,
                     "output folder: eval.md, eval.json, PNG plots (--out: the old name)");
      app.add_option(
             "--detectors", a->detectors,
             "comma-separated: " +
                 [] {
                   std::string n;
                   for (const auto& s : eval::DetectorRegistry().names()) n += s + " ";
                   return n + "(+ deeplsd when built)";
                 }())
          ->capture_default_str();
      app.add_option("--lines", a->lines_dirs,
                     "NAME=DIR: score segment files DIR/<pair>_<0|1>.{json,csv,txt,npy} as detector NAME "
                     "(pixel-centre coordinates; see --export-pairs)");
      app.add_option("--protocol", a->protocol, "auto | synthetic | hpatches | york-urban")
          ->capture_default_str();
      app.add_option("--variants", a->variants,
                     "photometric variants of synthetic pairs (none: only the VP metrics)")
          ->capture_default_str();
      app.add_option("--seed", a->seed,
                     "seed of homographies, photometric draws and RANSAC (homographies, VPs)")
          ->capture_default_str();
      app.add_option("--max-images", a->max_images, "use the first N images / pairs (0 = all)");
      app.add_option("--hpatches-max-side", a->hpatches_max_side, "HPatches longer-side cap")
          ->capture_default_str();
      app.add_option("--export-pairs", a->export_pairs,
                     "write the pair images and H to DIR/<dataset>/ instead of evaluating");
      app.add_option("--device", a->device, "deeplsd detector: device")->capture_default_str();
      app.add_option("--threads", a->threads,
                     "deeplsd detector: CPU threads (0 = all; the results do not depend on it)")
          ->capture_default_str()
          ->check(CLI::Range(0, 4096));
      add_precision_option(app, a->precision);
      app.add_option("--weights", a->weights, "deeplsd detector: weights (.dlsd)");
      app.add_option("--hest", a->hest,
                     "homography estimation: ref (LBD of both sets on image 0, as the reference), image1 "
                     "(image-1 lines described on image 1), both, none")
          ->capture_default_str();
      app.add_flag("--no-vp", a->no_vp, "skip the VP metrics on York Urban folders");
      app.add_option("--vp-max-angle", a->vp.max_angle_deg,
                     "VP search: no segment supports a VP more than this many degrees off its direction "
                     "(0 = off: the reference's d_VP alone)")
          ->check(CLI::Range(0.0, 89.0))
          ->capture_default_str();
      app.add_flag("--vp-merge-duplicates", a->vp.merge_duplicates,
                   "VP search: merge near-duplicate VPs after the search, as `deeplsd vp` does "
                   "(default: the search's models as they are, as the reference's Progressive-X)");
      app.add_option("--vp-length-weight", a->vp.length_weight,
                     "VP search: segments weigh (L / L_max)^E (1 = the reference's Progressive-X weights, "
                     "0 = all alike)")
          ->check(CLI::Range(0.0, 4.0))
          ->capture_default_str();
      app.add_flag("!--no-per-pair", a->per_pair, "leave per-pair results out of eval.json");
      app.add_flag("--overwrite", a->overwrite, "replace existing output files");
      app.add_flag("-q,--quiet", a->quiet, "no progress or summary lines on stderr");
      return [a] { return run(*a); };
    }};

}  // namespace
}  // namespace dlsd::cli
