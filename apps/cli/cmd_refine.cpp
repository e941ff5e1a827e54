// deeplsd refine --lines IN -o OUT --df DF.pfm --af AF.pfm [--image IMG] [--no-vp]: DeepLSD's
// line refinement (docs/refine.md) for segments from any detector. Until the network backend is
// wired in here, the fields come from PFM files (e.g. `deeplsd fields IMG --df DF.pfm --af AF.pfm`).
#include <filesystem>
#include <iostream>
#include <optional>

#include "command.hpp"
#include "dlsd/error.hpp"
#include "dlsd/fields/orientation.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/io/lines_io.hpp"
#include "dlsd/io/pfm.hpp"
#include "dlsd/refine/df_fit.hpp"
#include "dlsd/refine/grad_fit.hpp"
#include "dlsd/refine/refine.hpp"
#include "output.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {

std::string vps_json(const std::vector<refine::Vp>& vps, const std::vector<int>& assignment, int width,
                     int height,
                     double threshold);  // cmd_vp.cpp
void write_vp_json_file(const std::string& path, const std::string& text, bool overwrite);

namespace {

struct RefineArgs {
  std::string image, lines, out, df, af, vps_out, preset = "refiner", frame = "center";
  bool no_vp = false, df_fit = false, grad_fit = false, overwrite = false, quiet = false;
  std::optional<double> lambda_df, lambda_angle, lambda_vp;
  double vp_threshold = 1.0;
  int threads = 0;
  std::uint64_t seed = 0;
  ImageArgs image_args;
  OutputPlan plan;
};

void check_size(const Image<float>& f, int w, int h, const std::string& what, const std::string& path) {
  if (f.width() != w || f.height() != h)
    fail(ErrorKind::Input, what + " " + path + " is " + std::to_string(f.width()) + "x" +
                               std::to_string(f.height()) + ", expected " + std::to_string(w) + "x" +
                               std::to_string(h));
}

int run(const RefineArgs& a) {
  if (a.grad_fit && a.image.empty()) fail(ErrorKind::Usage, "--grad-fit needs --image");
  if (a.df.empty() || a.af.empty())
    fail(ErrorKind::Usage,
         "refine needs the distance and angle fields as PFM files, --df DF.pfm --af AF.pfm (make them with "
         "`deeplsd fields IMAGE --df DF.pfm --af AF.pfm`); computing them from --image alone is not wired in "
         "yet");
  refine::Options opt;
  if (a.preset == "refiner")
    opt = refine::Options::line_refiner();
  else if (a.preset == "deeplsd")
    opt = refine::Options::deeplsd_optimize();
  else
    fail(ErrorKind::Usage, "--preset must be refiner or deeplsd (got '" + a.preset + "')");
  if (a.lambda_df) opt.lambda_df = *a.lambda_df;
  if (a.lambda_angle) opt.lambda_angle = *a.lambda_angle;
  if (a.lambda_vp) opt.lambda_vp = *a.lambda_vp;
  opt.use_vps = !a.no_vp;
  opt.vp_threshold = a.vp_threshold;
  opt.num_threads = a.threads;
  opt.vp.seed = a.seed;
  const double frame = frame_offset(a.frame);
  if (!io::is_lines_extension(a.out))
    fail(ErrorKind::Usage, "-o " + a.out + ": not a segment file (.json .csv .txt .npy)");
  if (!a.overwrite && fs::exists(a.out))
    fail(ErrorKind::Usage, "'" + a.out + "' exists; pass --overwrite to replace it");
  if (!a.vps_out.empty() && !a.overwrite && fs::exists(a.vps_out))
    fail(ErrorKind::Usage, "'" + a.vps_out + "' exists; pass --overwrite to replace it");

  const Image<float> df = io::read_pfm(a.df);
  Image<float> af = io::read_pfm(a.af);
  check_size(af, df.width(), df.height(), "--af", a.af);
  Image<std::uint8_t> gray;
  if (!a.image.empty()) {
    gray = io::load_gray(a.image, a.image_args.load());
    if (gray.width() != df.width() || gray.height() != df.height())
      fail(ErrorKind::Input, "--image " + a.image + " is " + std::to_string(gray.width()) + "x" +
                                 std::to_string(gray.height()) + " but the fields are " +
                                 std::to_string(df.width()) + "x" + std::to_string(df.height()));
    af = fields::oriented_level_angle(af.view(), gray.view(), false);  // as DeepLSD's wrappers (facts 7.1)
  }
  io::LinesFile in = io::read_lines(a.lines);
  io::check_image_size(in, a.lines, df.width(), df.height(), "the fields (--df " + a.df + ")");
  for (Segment& s : in.lines) s = shifted(s, -frame);  // the library works in pixel centres
  refine::Result r = refine::refine(df.view(), af.view(), in.lines, opt);
  if (a.df_fit) r.lines = refine::fit_to_distance_field(df.view(), r.lines).lines;  // after, as detect does
  if (a.grad_fit) r.lines = refine::fit_to_image_gradient(gray.view(), r.lines).lines;  // last, as detect

  io::LinesFile out;
  out.width = df.width();
  out.height = df.height();
  for (const Segment& s : r.lines) out.lines.push_back(shifted(s, frame));
  // No scores: the input's describe the segments before they moved (README "Reliability").
  if (opt.use_vps) {
    std::vector<double> vp(r.assignment.begin(), r.assignment.end());
    out.extra["vp"] = std::move(vp);
  }
  io::write_lines(a.out, out, a.plan.write);
  if (!a.vps_out.empty())
    write_vp_json_file(a.vps_out, vps_json(r.vps, r.assignment, df.width(), df.height(), opt.vp_threshold),
                       true);
  if (!a.quiet)
    std::cerr << "deeplsd: refined " << r.lines.size() << " segments" << (opt.use_vps ? " with " : "")
              << (opt.use_vps ? std::to_string(r.vps.size()) + " VPs" : "") << " -> " << a.out << "\n";
  return 0;
}

Register reg{
    "refine", "Refine segments of any detector on DeepLSD's distance/angle fields, with vanishing points",
    [](CLI::App& app) -> Runner {
      auto a = std::make_shared<RefineArgs>();
      app.add_option("--lines", a->lines, "input segments (.json .csv .txt .npy)")->required();
      app.add_option("-o,--output", a->out,
                     "output segments (.json .csv .txt .npy); json adds a per-line \"vp\"")
          ->required();
      app.add_option("--image", a->image, "the image: orients the AF by its gradient (as DeepLSD does)");
      app.add_option("--df", a->df, "distance field (PFM, pixels), e.g. from `deeplsd fields`");
      app.add_option("--af", a->af, "angle field (PFM, radians in [0, pi) or oriented in [0, 2 pi))");
      app.add_flag("--no-vp", a->no_vp, "no vanishing points: one pass of line refinement");
      app.add_flag(
          "--df-fit", a->df_fit,
          "then fit each segment to the DF at pixel centres (sub-pixel; our addition, docs/refine.md)");
      app.add_flag(
          "--grad-fit", a->grad_fit,
          "then fit each segment to the image gradient (needs --image; our addition, docs/refine.md)");
      app.add_option("--preset", a->preset,
                     "refiner: raw DF, lambda_vp 0.2 (LineRefiner); deeplsd: DF^(1/4), lambda_vp 0.5")
          ->capture_default_str();
      app.add_option("--lambda-df", a->lambda_df, "weight of the DF term (default 1)");
      app.add_option("--lambda-angle", a->lambda_angle, "weight of the angle term (default 1)");
      app.add_option("--lambda-vp", a->lambda_vp, "weight of the VP term (default from --preset)");
      app.add_option("--vp-threshold", a->vp_threshold, "t_VP: VP assignment threshold in pixels")
          ->capture_default_str();
      app.add_option("--vps", a->vps_out, "also write the VPs and assignment (JSON as `deeplsd vp`)");
      app.add_option("--threads", a->threads, "threads (0 = all cores)")->capture_default_str();
      add_image_options(app, a->image_args);
      add_output_options(app, a->plan);
      app.add_option("--frame", a->frame, std::string(kFrameHelp) + ", of the input and the output")
          ->capture_default_str();
      app.add_option("--seed", a->seed, "VP detection seed")->capture_default_str();
      app.add_flag("--overwrite", a->overwrite, "replace existing output files");
      app.add_flag("-q,--quiet", a->quiet, "no progress or information lines on stderr (errors stay)");
      return [a]() { return run(*a); };
    }};

}  // namespace
}  // namespace dlsd::cli
