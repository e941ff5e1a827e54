// deeplsd lsd INPUT... -o OUT: the Line Segment Detector alone (docs/lsd.md).
//   --classic            LSD 1.6 (IPOL 2012) with its published defaults
//   (default)            pytlsd's variant, the one DeepLSD calls (facts 4.2)
//   --gradnorm/--gradangle  external gradient field (PFM), DeepLSD mode; --grad-nfa
#include <filesystem>
#include <iostream>
#include <optional>

#include "batch.hpp"
#include "command.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/io/lines_io.hpp"
#include "dlsd/io/pfm.hpp"
#include "dlsd/lsd/lsd.hpp"
#include "output.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {
namespace {

struct LsdArgs {
  std::vector<std::string> inputs;
  std::string out, gradnorm, gradangle, frame = "center", format, shard = "0/1";
  bool classic = false, grad_nfa = false, overwrite = false, recursive = false, quiet = false;
  std::optional<double> scale, sigma_scale, density_th;  // unset: the variant's default
  double quant = 2.0, ang_th = 22.5, log_eps = 0.0;
  int threads = 1;
  lsd::Options opt;
  ImageArgs image;
  OutputPlan plan;
};

lsd::Coords parse_frame(const std::string& s) {
  if (s == "center") return lsd::Coords::PixelCenter;
  if (s == "corner") return lsd::Coords::PixelCorner;
  if (s == "pytlsd") return lsd::Coords::Pytlsd;
  if (s == "lsd16") return lsd::Coords::Lsd16;
  if (s == "native") return lsd::Coords::Native;
  fail(ErrorKind::Usage, "--frame must be center, corner, pytlsd, lsd16 or native (got '" + s + "')");
}

Image<float> to_float(const Image<std::uint8_t>& g) {
  Image<float> f(g.width(), g.height());
  for (std::size_t i = 0; i < g.size(); ++i) f.data()[i] = float(g.data()[i]);
  return f;
}

void write_result(const lsd::Result& r, int w, int h, const std::string& path, const OutputPlan& plan) {
  io::LinesFile f;
  f.width = w;
  f.height = h;
  std::vector<double> widths, p;
  for (const auto& d : r.lines) {
    f.lines.push_back(d.seg);
    f.scores.push_back(d.log_nfa);  // -log10(NFA)
    widths.push_back(d.width);
    p.push_back(d.p);
  }
  f.extra["widths"] = std::move(widths);
  f.extra["p"] = std::move(p);  // angle precision (fraction of pi)
  write_segments(f, path, plan);
}

void check_writable(const std::string& path, bool overwrite) {
  if (!overwrite && fs::exists(path))
    fail(ErrorKind::Usage, "'" + path + "' exists; pass --overwrite to replace it");
}

lsd::Result detect_one(lsd::Detector& det, const LsdArgs& a, const Image<float>& img) {
  if (a.gradnorm.empty()) return det.detect(img.view());
  const Image<float> mag = io::read_pfm(a.gradnorm), ang = io::read_pfm(a.gradangle);
  if (mag.width() != img.width() || mag.height() != img.height())
    fail(ErrorKind::Input, "--gradnorm " + a.gradnorm + " is " + std::to_string(mag.width()) + "x" +
                               std::to_string(mag.height()) + ", the image " + std::to_string(img.width()) +
                               "x" + std::to_string(img.height()));
  return det.detect(img.view(), lsd::GradientField{mag.view(), ang.view()});
}

int run(LsdArgs& a) {
  a.opt = a.classic ? lsd::Options{} : lsd::pytlsd_options(a.grad_nfa);
  a.opt.grad_nfa = a.grad_nfa;
  if (a.scale) a.opt.scale = *a.scale;
  if (a.sigma_scale) a.opt.sigma_scale = *a.sigma_scale;
  if (a.density_th) a.opt.density_th = *a.density_th;
  a.opt.quant = a.quant;
  a.opt.ang_th = a.ang_th;
  a.opt.log_eps = a.log_eps;
  a.opt.threads = a.threads;
  a.opt.coords = parse_frame(a.frame);
  if (a.gradnorm.empty() != a.gradangle.empty())
    fail(ErrorKind::Usage, "--gradnorm and --gradangle go together");
  if (a.grad_nfa && a.gradnorm.empty()) fail(ErrorKind::Usage, "--grad-nfa needs --gradnorm/--gradangle");
  lsd::Detector det(a.opt);  // validates the options
  const io::LoadOptions load = a.image.load();
  auto files = expand_inputs(a.inputs, a.recursive);
  const bool single_input = a.inputs.size() == 1 && files.size() == 1 && files[0] == a.inputs[0];
  const OutputPlan plan = plan_output(a.plan, a.out, a.format, single_input, files.size());
  if (!plan.single && !a.gradnorm.empty())
    fail(ErrorKind::Usage, "--gradnorm/--gradangle take one input image");
  if (plan.single) {
    if (!plan.to_stdout) check_writable(a.out, a.overwrite);
    const Image<float> img = to_float(io::load_gray(files[0], load));
    const lsd::Result r = detect_one(det, a, img);
    write_result(r, img.width(), img.height(), a.out, plan);
    if (!a.quiet)
      std::cerr << "deeplsd: " << files[0] << " -> " << a.out << " (" << r.lines.size() << " lines)\n";
    return 0;
  }
  files = apply_shard(files, parse_shard(a.shard));
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) fail(ErrorKind::Input, "-o " + a.out + ": cannot create the output folder: " + ec.message());
  const auto outs = output_paths(files, a.out, "." + plan.format);
  Progress progress("lsd", files.size(), a.quiet);
  std::size_t failed = 0;
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (!a.overwrite && fs::exists(outs[i])) {  // resumable
      progress.tick();
      continue;
    }
    try {
      const Image<float> img = to_float(io::load_gray(files[i], load));
      write_result(det.detect(img.view()), img.width(), img.height(), outs[i], plan);
      progress.tick();
    } catch (const Error& e) {
      if (e.kind() == ErrorKind::Usage) throw;
      std::cerr << (a.quiet ? "" : "\n") << "deeplsd: skipping " << files[i] << ": " << e.what() << "\n";
      ++failed;
      progress.tick(1, true);
    }
  }
  progress.finish();
  return failed ? int(ErrorKind::Input) : 0;
}

Register reg{
    "lsd", "LSD line segments (LSD 1.6 with --classic, else pytlsd's variant; external gradients)",
    [](CLI::App& app) -> Runner {
      auto a = std::make_shared<LsdArgs>();
      app.add_option("inputs", a->inputs, "images (PNG, JPEG, PGM/PPM, PFM), folders, glob patterns or list files")->required();
      app.add_option(
             "-o,--output", a->out,
             "one image: a segment file (.json .csv .txt .npy) or - (standard output); several: a folder")
          ->required();
      app.add_flag("--classic", a->classic, "LSD 1.6 as published (density refinement, +0.5 output)");
      app.add_option("--gradnorm", a->gradnorm, "external gradient magnitude (PFM, image size)");
      app.add_option("--gradangle", a->gradangle,
                     "external level-line angle (PFM, radians, -1024 = undefined)");
      app.add_flag("--grad-nfa", a->grad_nfa, "validate external-gradient segments on the image gradient");
      app.add_option("--scale", a->scale, "sub-sampling factor (default 0.8)");
      app.add_option("--sigma-scale", a->sigma_scale, "Gaussian sigma = sigma_scale / scale (default 0.6)");
      app.add_option("--density-th", a->density_th,
                     "LSD 1.6 density threshold (default 0.7; --classic only)");
      app.add_option("--quant", a->quant, "gradient quantization bound")->capture_default_str();
      app.add_option("--ang-th", a->ang_th, "angle tolerance in degrees")->capture_default_str();
      app.add_option("--log-eps", a->log_eps, "detection threshold on -log10(NFA)")->capture_default_str();
      app.add_option(
             "--frame,--coords", a->frame,
             "coordinate frame (exact at every scale): center (integer = pixel centre, default) | corner "
             "(+0.5) | pytlsd (what pytlsd prints: center + 0.5 / scale) | lsd16 (what LSD 1.6 prints: "
             "center) | native (pytlsd's for the default variant, lsd16's with --classic); docs/lsd.md")
          ->capture_default_str();
      app.add_option("--threads", a->threads, "threads for the per-pixel stages (0 = all)")
          ->capture_default_str();
      app.add_option(
          "--format", a->format,
          "json | csv | txt | npy (default json) of a batch's files or of -o -; must match a file's "
          "extension");
      add_image_options(app, a->image);
      add_output_options(app, a->plan);
      app.footer(
          "Scores: each segment's -log10(NFA), LSD's significance (higher = more significant; a segment "
          "is kept when it exceeds --log-eps), in \"scores\" (json), the score column (csv, txt) and "
          "the 5th column of an N x 5 .npy.");
      app.add_flag("--overwrite", a->overwrite, "replace existing outputs");
      app.add_option("--shard", a->shard, "process the I-th of N deterministic parts, e.g. 3/8; auto = from a Slurm array or Kubernetes Indexed Job")
          ->capture_default_str();
      app.add_flag("-r,--recursive", a->recursive, "descend into sub-folders");
      app.add_flag("-q,--quiet", a->quiet, "no progress or information lines on stderr (errors stay)");
      return [a]() { return run(*a); };
    }};

}  // namespace
}  // namespace dlsd::cli
