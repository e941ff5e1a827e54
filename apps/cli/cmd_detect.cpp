// deeplsd detect INPUT... -o OUT: DeepLSD line detection on one image or a whole collection.
#include <unistd.h>

#include <cerrno>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>
#include <system_error>

#include "batch.hpp"
#include "command.hpp"
#include "dlsd/detector/detector.hpp"
#include "dlsd/detector/viz.hpp"
#include "dlsd/error.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/io/lines_io.hpp"
#include "memory_option.hpp"
#include "output.hpp"
#include "vulkan_options.hpp"

namespace fs = std::filesystem;

namespace dlsd::cli {
namespace {

struct DetectArgs {
  std::vector<std::string> inputs;
  std::string out, draw, fields, format, shard = "0/1", filtering = "normal", frame = "center",
                                         rank = "score";
  bool overwrite = false, recursive = false, timings = false, no_grad_nfa = false, quiet = false,
       no_pipeline = false, reference_pipeline = false;
  DetectorOptions opt;
  ImageArgs image;
  OutputPlan plan;
};

void check_writable(const std::string& path, bool overwrite) {
  if (!overwrite && fs::exists(path))
    fail(ErrorKind::Usage, "'" + path + "' exists; pass --overwrite to replace it");
}

// Creates the folder `dir` (of option `what`) when `create`, then checks that a file can be made
// in it, so that an unwritable output fails at once, naming the folder, instead of after the
// network has run (or, in a batch, once per image). Exit code 2 like every failed write.
void ensure_writable_dir(const std::string& what, const fs::path& dir, bool create) {
  std::error_code ec;
  if (create) fs::create_directories(dir, ec);
  if (ec)
    fail(ErrorKind::Input,
         what + ": cannot create the output folder '" + dir.string() + "': " + ec.message());
  if (!fs::is_directory(dir, ec))
    fail(ErrorKind::Input,
         what + ": the output folder '" + dir.string() + "' does not exist or is not a folder");
  const fs::path probe = dir / (".deeplsd-write-probe-" + std::to_string(::getpid()));
  errno = 0;
  if (!std::ofstream(probe)) {
    const std::string why = errno ? std::generic_category().message(errno) : "cannot create files";
    fail(ErrorKind::Input, what + ": the output folder '" + dir.string() + "' is not writable: " + why);
  }
  fs::remove(probe, ec);
}

fs::path parent_or_dot(const std::string& file) {
  const fs::path p = fs::path(file).parent_path();
  return p.empty() ? fs::path(".") : p;
}

// The segment file in the output frame (--frame); write_segments writes it atomically.
io::LinesFile segment_file(const DetectResult& r, double frame_offset) {
  io::LinesFile f;
  f.width = r.width;
  f.height = r.height;
  for (const Segment& s : r.lines) f.lines.push_back(shifted(s, frame_offset));
  f.scores = r.scores;
  if (!r.vp_index.empty()) f.extra["vp"] = std::vector<double>(r.vp_index.begin(), r.vp_index.end());
  return f;
}

void print_timings(const std::string& name, const DetectResult& r) {
  std::cerr << name << ":";
  for (const auto& t : r.timings) std::cerr << " " << t.stage << " " << t.ms << " ms";
  std::cerr << " (" << r.lines.size() << " lines)\n";
}

// The outputs (files, pictures) of one detected image.
void write_outputs(const Detector& det, ImageView<const std::uint8_t> img, const DetectResult& r,
                   const std::string& out, const OutputPlan& plan, double frame, const std::string& draw,
                   const std::string& fields, bool timings, const std::string& name) {
  // The pictures first: the segment file marks the image as finished for a resumed batch.
  if (!draw.empty()) viz::save_overlay(draw, img, r.lines, /*corner_origin=*/false);
  if (!fields.empty())
    viz::save_fields(fields, r.fields.df.view(), r.fields.af.view(), float(det.options().lines.r));
  write_segments(segment_file(r, frame), out, plan);
  if (timings) print_timings(name, r);
}

int run_single(DetectArgs& a, const std::string& input) {
  if (!a.plan.to_stdout) {
    check_writable(a.out, a.overwrite);
    ensure_writable_dir("-o " + a.out, parent_or_dot(a.out), false);
  }
  if (!a.draw.empty()) {
    check_writable(a.draw, a.overwrite);
    ensure_writable_dir("--draw " + a.draw, parent_or_dot(a.draw), false);
  }
  if (!a.fields.empty()) {
    check_writable(a.fields, a.overwrite);
    ensure_writable_dir("--fields " + a.fields, parent_or_dot(a.fields), false);
  }
  const Image<std::uint8_t> img = io::load_gray(input, a.image.load());
  Detector det(a.opt);
  DetectResult r = det.fields(img.view());
  det.release_network_memory();  // one image: the CPU stage need not sit on top of the activations
  det.lines(img.view(), r);
  write_outputs(det, img.view(), r, a.out, a.plan, frame_offset(a.frame), a.draw, a.fields, a.timings, input);
  if (!a.quiet) std::cerr << "deeplsd: " << input << " -> " << a.out << " (" << det.backend_name() << ")\n";
  return 0;
}

int run_batch(DetectArgs& a, std::vector<std::string> files) {
  files = apply_shard(files, parse_shard(a.shard));
  ensure_writable_dir("-o " + a.out, a.out, true);
  const auto outs = output_paths(files, a.out, "." + a.plan.format);
  const auto draws = a.draw.empty() ? std::vector<std::string>() : output_paths(files, a.draw, ".png");
  const auto fviz =
      a.fields.empty() ? std::vector<std::string>() : output_paths(files, a.fields, "_fields.png");
  if (!a.draw.empty()) ensure_writable_dir("--draw " + a.draw, a.draw, true);
  if (!a.fields.empty()) ensure_writable_dir("--fields " + a.fields, a.fields, true);
  Detector det(a.opt);
  if (!a.quiet)
    std::cerr << "deeplsd: " << files.size() << " images -> folder " << a.out << ", backend "
              << det.backend_name() << "\n";
  Progress progress("detect", files.size(), a.quiet);
  std::vector<std::size_t> todo;  // resumable: finished images are skipped
  for (std::size_t i = 0; i < files.size(); ++i)
    if (!a.overwrite && fs::exists(outs[i]))
      progress.tick();
    else
      todo.push_back(i);
  std::size_t failed = 0;
  auto report = [&](const std::string& what, const std::string& file, const std::string& why) {
    std::cerr << (a.quiet ? "" : "\n") << "deeplsd: " << what << file << ": " << why << "\n";
    ++failed;
    progress.tick(1, true);
  };
  // The network of image k runs while image k-1's CPU stages and outputs are made and image k+1
  // is read (Detector::detect_batch); --no-pipeline: one image after the other.
  det.detect_batch(
      todo.size(), [&](std::size_t k) { return io::load_gray(files[todo[k]], a.image.load()); },
      [&](std::size_t k, ImageView<const std::uint8_t> img, DetectResult* r, std::exception_ptr error) {
        const std::size_t i = todo[k];
        if (error) {
          try {
            std::rethrow_exception(error);
          } catch (const Error& e) {
            if (e.kind() == ErrorKind::Device || e.kind() == ErrorKind::Usage) throw;  // ends the batch
            report("skipping ", files[i], e.what());
          } catch (const std::exception& e) {
            report("skipping ", files[i], e.what());
          }
          return;
        }
        try {
          write_outputs(det, img, *r, outs[i], a.plan, frame_offset(a.frame), draws.empty() ? "" : draws[i],
                        fviz.empty() ? "" : fviz[i], a.timings, files[i]);
          progress.tick();
        } catch (const std::exception& e) {
          report("error: ", files[i], e.what());
        }
      },
      !a.no_pipeline);
  progress.finish();
  if (failed) {
    std::cerr << "deeplsd: " << failed << " of " << files.size() << " images failed\n";
    return int(ErrorKind::Input);
  }
  return 0;
}

Register reg{"detect", "DeepLSD line segments of images (JSON/CSV/TXT/NPY), with overlays", [](CLI::App& app) -> Runner {
  auto a = std::make_shared<DetectArgs>();
  a->opt.max_side = 4096;  // the processing size; memory is bounded by tiling (--memory-limit) at any size
  app.add_option("inputs", a->inputs, "images (PNG, JPEG, PGM/PPM, PFM), folders, glob patterns or list files")->required();
  app.add_option("-o,--output", a->out,
                 "one image: a segment file (.json .csv .txt .npy) or - (standard output); several: a folder")
      ->required();
  app.add_option("--weights", a->opt.weights, "model weights (.dlsd); default: the bundled model");
  app.add_option("--device", a->opt.device, "auto | cpu | reference | vulkan | vulkan:<index|name>")->capture_default_str();
  add_precision_option(app, a->opt.precision);
  a->opt.tuning_cache = tuning_cache_dir();
  app.add_option("--filtering", a->filtering, "DF/AF inlier filter: normal | strict | off")->capture_default_str();
  app.add_flag("--no-grad-nfa", a->no_grad_nfa, "validate segments on the fields only (night, fog, blur)");
  auto* nfa_sigma = app.add_option("--nfa-sigma", a->opt.lines.nfa_sigma,
                 "blur (px) of the image whose gradient validates segments (0 = raw image, as the reference)")
      ->capture_default_str();
  auto* faint = app.add_flag("--faint-edges", a->opt.lines.faint_edges,
               "validate edges down to 10 grey levels (threshold scaled by the blur; NFA on the gradient windows "
               "along the line) at every length: more lines, lower repeatability (docs/detect.md \"Faint edges\")");
  auto* faint_len = app.add_option("--faint-min-length", a->opt.lines.faint_min_length,
                 "segments at least this long (px of the processing size) that the validation rejects get the "
                 "faint-edges validation (0 = never)")
      ->capture_default_str();
  auto* faint_score =
      app.add_option(
             "--faint-min-score", a->opt.lines.faint_min_score,
             "shorter segments that the validation rejects get the faint-edges validation too, and are kept "
             "if the final segment's score there (-log10 NFA, at the input's resolution) is at least this "
             "(0 = never)")
          ->capture_default_str();
  auto* valley =
      app.add_option("--valley-max-df", a->opt.lines.valley_max_df,
                     "after LSD on the band, LSD again on the DF's valley floor outside it, where "
                     "the DF is under this (px; 0 = off; 1.5 = the filter's DF bound): faint short "
                     "edges whose DF the model leaves blunt (docs/detect.md \"Valley floors\")")
          ->capture_default_str();
  auto* grad_thresh = app.add_option("--grad-thresh", a->opt.lines.grad_thresh, "surrogate gradient threshold (DF > r - t is undefined)")->capture_default_str();
  app.add_flag("--multiscale", a->opt.multiscale, "fuse the fields of scales 1 and 1.5");
  app.add_option("--max-side", a->opt.max_side, "downscale images whose longer side exceeds this (0 = native, any size)")->capture_default_str();
  app.add_option("--min-length", a->opt.min_length, "drop shorter segments (input pixels)")->capture_default_str();
  app.add_option("--max-lines", a->opt.max_lines, "keep N segments (0 = all): the best by --rank")
      ->capture_default_str();
  app.add_option("--rank", a->rank,
                 "--max-lines keeps the highest scores (score) or the longest (length, as LIMAP)")
      ->capture_default_str();
  app.add_option("--threads", a->opt.threads, "CPU threads (0 = all)")->capture_default_str();
  add_memory_limit(app, a->opt.memory_limit);
  app.add_flag("--refine", a->opt.refine, "refine segments against DF/AF and vanishing points (docs/refine.md)");
  app.add_flag("--no-vp", [a](int64_t) { a->opt.refine_vps = false; }, "refine without vanishing points");
  auto* no_df_fit = app.add_flag("--no-df-fit", [a](int64_t) { a->opt.df_fit = false; },
               "skip the sub-pixel fit of each segment to the DF (docs/refine.md)");
  auto* no_grad_fit = app.add_flag("--no-grad-fit", [a](int64_t) { a->opt.grad_fit = false; },
               "skip the sub-pixel fit of each segment to the image gradient (docs/refine.md)");
  auto* no_extend = app.add_flag(
      "--no-extend", [a](int64_t) { a->opt.extend_ends = false; },
      "keep each segment's ends where LSD put them (default: moved outward while the image shows the "
      "edge and the DF a line there; docs/refine.md \"End extension\")");
  auto* fit_sigma = app.add_option("--grad-fit-sigma", a->opt.grad_fit_sigma,
                 "blur (px) of the image whose gradient the fit reads (equal to --nfa-sigma: one blur)")
      ->capture_default_str();
  auto* ref_filter = app.add_flag("--reference-filter", [a](int64_t) { a->opt.lines.filter_image_angle = false; },
               "the reference's DF/AF filter: the AF alone tests directions (default: the image gradient may "
               "confirm a direction the AF misses, docs/detect.md \"Filter\")");
  app.add_flag("--reference-pipeline", a->reference_pipeline,
               "the reference pipeline after the network: --no-df-fit --no-grad-fit --no-extend "
               "--nfa-sigma 0 --grad-thresh 3 --reference-filter --faint-min-length 0 --faint-min-score 0 "
               "--valley-max-df 0 (docs/detect.md)")
      ->excludes(nfa_sigma)
      ->excludes(faint)
      ->excludes(faint_len)
      ->excludes(faint_score)
      ->excludes(valley)
      ->excludes(grad_thresh)
      ->excludes(no_df_fit)
      ->excludes(no_grad_fit)
      ->excludes(no_extend)
      ->excludes(fit_sigma)
      ->excludes(ref_filter);
  app.add_option(
      "--format", a->format,
      "json | csv | txt | npy (default json) of a batch's files or of -o -; must match a file's extension");
  app.add_option("--draw", a->draw, "overlay PNG (a folder in batch mode)");
  app.add_option("--fields", a->fields, "DF/AF picture PNG (a folder in batch mode)");
  add_image_options(app, a->image);
  add_output_options(app, a->plan);
  app.add_option("--frame", a->frame, kFrameHelp)->capture_default_str();
  app.add_flag("--timings", a->timings, "print per-stage times");
  app.add_flag("--no-pipeline", a->no_pipeline,
               "batch: one image after the other (default: image k's network runs while image k-1's CPU "
               "stages and outputs are made and image k+1 is read and uploaded)");
  app.add_flag("--overwrite", a->overwrite, "replace existing outputs (batch: otherwise finished images are skipped)");
  app.add_option("--shard", a->shard, "process the I-th of N deterministic parts, e.g. 3/8; auto = from a Slurm array or Kubernetes Indexed Job (docs/scale-out.md)")->capture_default_str();
  app.add_flag("-r,--recursive", a->recursive, "descend into sub-folders");
  app.add_flag("-q,--quiet", a->quiet, "no progress or information lines on stderr (errors stay)");
  app.footer(
      "Scores: each segment's -log10(NFA) (higher = more significant): LSD's rectangle of its detection, "
      "measured again at the final segment (after the fits and --refine) on the gradient that validated it "
      "(the image blurred by --nfa-sigma; the fields with --no-grad-nfa). Written as \"scores\" (json), "
      "the score column (csv, txt) and the 5th column of an N x 5 .npy (--plain-npy: N x 2 x 2).");
  return [a]() {
    a->opt.lines.filtering = detector::parse_filtering(a->filtering);
    a->opt.lines.grad_nfa = !a->no_grad_nfa;
    if (a->reference_pipeline) use_reference_pipeline(a->opt);
    a->opt.verbose = !a->quiet;
    a->opt.rank = detector::parse_rank(a->rank);
    (void)a->image.load();  // a bad --pixel-range or --frame is a usage error before any work
    (void)frame_offset(a->frame);
    auto files = expand_inputs(a->inputs, a->recursive);
    // One image named directly: a segment file, standard output, or an existing folder; anything
    // else: a batch into the folder -o (output.hpp).
    const bool single_input = a->inputs.size() == 1 && files.size() == 1 && files[0] == a->inputs[0];
    a->plan = plan_output(a->plan, a->out, a->format, single_input, files.size());
    check_picture_path("--draw", a->draw, !a->plan.single);
    check_picture_path("--fields", a->fields, !a->plan.single);
    if (a->plan.single) return run_single(*a, files[0]);
    return run_batch(*a, std::move(files));
  };
}};

}  // namespace
}  // namespace dlsd::cli
