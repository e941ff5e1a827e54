// The DeepLSD detector: image -> UNet (Vulkan or CPU) -> DF/AF -> surrogate gradient -> LSD ->
// DF/AF inlier filter -> segments (deeplsd-facts.md section 3).
//
// This is the public header for embedding (installed; docs/install.md): it exposes no network
// engine, Vulkan, OpenCV or Ceres type, so a program that only detects includes it and links
// DeepLSDVK::dlsd (or `pkg-config deeplsd-vk`).
//
// Threading contract: a Detector owns one network backend and is NOT safe to call from several
// threads at once; make one per thread. They may share one loaded Model (immutable, so the
// weights file is read once). lines() is const and thread-safe, so a pipeline may run fields()
// of image k+1 on one thread while another runs lines() of image k; detect_batch() is such a
// pipeline, with the network of one image on the device while the host works on its neighbours.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "dlsd/detector/line_options.hpp"
#include "dlsd/fields.hpp"
#include "dlsd/image.hpp"
#include "dlsd/segment.hpp"
#include "dlsd/timeline.hpp"

namespace dlsd {

struct DetectorOptions {
  std::string weights;          // .dlsd file; empty = the bundled default model
  std::string device = "auto";  // auto | cpu | reference | vulkan | vulkan:<index or name part>
  // Vulkan only: storage of activations and weights, "auto" (fp16 on GPUs with 16-bit storage,
  // fp32 on lavapipe), "fp32" or "fp16" (docs/vknet.md), and the directory of the per-device
  // tuning cache ("" = no file; the CLI passes $XDG_CACHE_HOME/deeplsd-vk).
  std::string precision = "auto";
  std::string tuning_cache;
  detector::LineOptions lines;  // grad_thresh, grad_nfa, filtering
  bool multiscale = false;      // fuse the fields of several scales (facts 1.6)
  std::vector<double> scales{1.0, 1.5};
  int max_side = 0;       // downscale (INTER_AREA) so that max(W, H) <= max_side; 0 = native
  double min_length = 0;  // drop segments shorter than this (input pixels)
  int max_lines = 0;      // keep the best lines by `rank`; 0 = all
  detector::Rank rank = detector::Rank::Score;
  int threads = 0;  // CPU backend threads; 0 = all
  // Memory the network stage may plan for, in bytes; larger images run as tiles whose stitched
  // fields equal the untiled ones (dlsd/net/tiling.hpp). 0 = the backend's default: the device's
  // largest heap for Vulkan, a share of physical memory for the CPU engine (cpu::default_cpu_budget).
  uint64_t memory_limit = 0;
  bool refine = false;     // refine the segments against DF/AF (facts 7; docs/refine.md)
  bool refine_vps = true;  // ... with vanishing points (alternating VP refits)
  // Sub-pixel fit of every segment to the DF (dlsd/refine/df_fit.hpp; our addition, not in the
  // reference), after the filter and after refine; with grad_fit also false, the reference
  // pipeline exactly.
  bool df_fit = true;
  // Then a sub-pixel fit to the image's own gradient, fused with the line by its uncertainty
  // (dlsd/refine/grad_fit.hpp; our addition): moves lines on clean images, barely on noisy ones.
  bool grad_fit = true;
  // Then each segment's ends moved outward along its fitted line while the image shows its edge
  // and the DF a line there (dlsd/refine/extend.hpp; our addition), on the fit's blurred image
  // (or the validation's without the fit; nothing without either).
  bool extend_ends = true;
  // Blur (px) of the image whose gradient the fit reads (refine::GradFitOptions::sigma). Equal to
  // lines.nfa_sigma, the validation's blur serves both (one blur per image instead of two).
  double grad_fit_sigma = 0.7;   // = refine::GradFitOptions{}.sigma (test_detector_api checks)
  bool verbose = false;          // say on stderr which device/backend was chosen and why
  detector::PlaneLog plane_log;  // optional: told of each full-size plane lines() makes
  void validate() const;         // throws dlsd::Error(Usage)
};

// The reference pipeline after the network (deeplsd-facts.md sections 3-4): no sub-pixel fits,
// validation on the raw image's gradient, the reference's gradient threshold (3) and its DF/AF
// filter (the AF alone tests directions); faint_edges off. Sets those options of `o` and leaves
// the rest (device, weights, filtering, refine, ...) alone. `deeplsd detect --reference-pipeline`,
// eval's -nofit variants, python `Detector(reference_pipeline=True)` / `Detector.reference()`.
void use_reference_pipeline(DetectorOptions& o);

struct StageTime {
  std::string stage;
  double ms = 0;
};

struct DetectResult {
  int width = 0, height = 0;  // input image size
  Segments lines;             // input-image pixels, integer = pixel centre (docs/detect.md),
                              // whatever frame the model was trained in (net::LineFrame)
  // -log10(NFA) of each final segment (after the fits and refine) as LSD's rectangle of its
  // detection, on the gradient that validated it (higher = more significant; docs/detect.md)
  std::vector<double> scores;
  std::vector<int> vp_index;               // with refine_vps: the VP of each segment (-1 none)
  std::vector<std::array<double, 3>> vps;  // homogeneous VPs in input pixels ([x, y, w], w = 0 at infinity)
  Fields fields;                           // DF/AF at the processing resolution (see `scale`)
  // The processing-size image when it differs from the input (empty at native size): made once
  // by fields(), read by lines().
  Image<std::uint8_t> processed;
  double scale = 1.0;  // processing size / input size
  int tiles = 1;       // network tiles of the (last) forward
  std::vector<StageTime> timings;
  // Where the work on this image ran, on the host's steady clock: "load" (detect_batch's load
  // callback), "resize", the network backend's spans (host "upload", "wait", "download"; device
  // "gpu:upload", "gpu:unet", "gpu:download" from GPU timestamps; "unet" on a CPU engine;
  // "network" for tiled and multiscale forwards) and "cpu-stages" (the whole of lines()).
  std::vector<TimeSpan> timeline;
};

// detect_batch's callbacks: `load(i)` returns image i; `done(i, image, result, error)` gets image
// i (empty when its load failed) and its result, or (result = nullptr) the exception that its
// load, network or CPU stages threw.
using BatchLoad = std::function<Image<std::uint8_t>(std::size_t index)>;
using BatchDone = std::function<void(std::size_t index, ImageView<const std::uint8_t> image,
                                     DetectResult* result, std::exception_ptr error)>;

// Where the bundled default model lives: $DLSD_MODEL, else share/deeplsd-vk/deeplsd.dlsd
// relative to the binary that holds this library (the executable or libdeeplsd-vk.so):
// <dir>/../share/... once installed (bin/ or lib/), <dir>/share/... in a build tree (the build
// copies it there). Throws Error(Input) naming the places tried when absent.
std::string default_model_path();

// Network weights loaded once from a .dlsd file, immutable, shared by any number of Detectors
// on any threads (each still builds its own backend from them).
class Model {
 public:
  // Empty path = the bundled model (default_model_path()). Throws Error(Input) for a bad file.
  static std::shared_ptr<const Model> load(const std::string& path = "");
  ~Model();
  Model(const Model&) = delete;
  Model& operator=(const Model&) = delete;
  const std::string& path() const;
  bool is_tiny() const;  // widths [32, 64, 128, 256] (else the full [64, 128, 256, 512])

  struct Impl;  // the engine's weights (not part of the public interface)
  const Impl& impl() const { return *impl_; }

 private:
  explicit Model(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class Detector {
 public:
  // Loads options.weights (empty = the bundled model).
  explicit Detector(const DetectorOptions& options);
  // Uses an already loaded model; options.weights is then ignored.
  Detector(const DetectorOptions& options, std::shared_ptr<const Model> model);
  ~Detector();
  Detector(const Detector&) = delete;
  Detector& operator=(const Detector&) = delete;

  // The whole pipeline on a grayscale image.
  DetectResult detect(ImageView<const std::uint8_t> gray);

  // The two halves, for pipelining: the network stage (not thread-safe) ...
  DetectResult fields(ImageView<const std::uint8_t> gray);
  // ... and the CPU stage, which completes `r` (const, thread-safe).
  void lines(ImageView<const std::uint8_t> gray, DetectResult& r) const;
  // Returns the network stage's memory to the system (a later fields() obtains it again, at the
  // cost of fresh pages): after the last image's fields(), before its lines(), so that the CPU
  // stage's planes do not add to the network's activations (one 12 MP photo per process).
  void release_network_memory();

  // A batch of `count` images, results identical to detect() on each. load(i) is called in
  // order on the calling thread; done(i, ...) in order, one call at a time, from the calling
  // thread or the pipeline's worker thread. An error of one image goes to done() and the batch
  // goes on; an exception that done() throws ends the batch: detect_batch rethrows it once the
  // work in flight has finished. With `pipeline`, image k's network runs (on the device, two
  // forwards in flight where the backend has them: Vulkan) while a worker thread runs image
  // k-1's CPU stages and done(), and the calling thread loads and uploads image k+1; without it,
  // one image after the other on the calling thread (the baseline).
  void detect_batch(std::size_t count, const BatchLoad& load, const BatchDone& done, bool pipeline = true);

  const std::string& backend_name() const;
  const DetectorOptions& options() const;
  std::shared_ptr<const Model> model() const;  // to make more Detectors on the same weights

 private:
  void refine_lines(ImageView<const float> oriented, DetectResult& r, Segments& segs) const;
  void fit_lines(DetectResult& r, Segments& segs) const;
  void grad_fit_lines(ImageView<const float> fit_image, DetectResult& r, Segments& segs) const;
  void extend_lines(ImageView<const float> blurred, DetectResult& r, Segments& segs) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dlsd
