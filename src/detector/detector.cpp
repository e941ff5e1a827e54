#include "dlsd/detector/detector.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <future>
#include <iostream>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <utility>

#include "backends.hpp"
#include "dlsd/detector/lines_from_fields.hpp"
#include "dlsd/error.hpp"
#include "dlsd/net/weights_io.hpp"
#include "dlsd/refine/df_fit.hpp"
#include "dlsd/refine/extend.hpp"
#include "dlsd/refine/grad_fit.hpp"
#include "dlsd/refine/refine.hpp"

namespace dlsd {
namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
double ns_to_ms(int64_t ns) {
  return double(ns) * 1e-6;
}

cv::Mat as_mat(ImageView<const std::uint8_t> g) {
  return cv::Mat(g.height, g.width, CV_8UC1, const_cast<std::uint8_t*>(g.data), std::size_t(g.stride));
}
cv::Mat as_mat(const Image<float>& f) {
  return cv::Mat(f.height(), f.width(), CV_32FC1, const_cast<float*>(f.data()));
}
Image<float> from_mat(const cv::Mat& m) {
  Image<float> out(m.cols, m.rows);
  for (int y = 0; y < m.rows; ++y) std::copy_n(m.ptr<float>(y), m.cols, out.data() + std::size_t(y) * m.cols);
  return out;
}

// The image the network sees when it is not the input: the INTER_AREA reduction to max_side
// (empty when the input already fits).
Image<std::uint8_t> reduced_image(ImageView<const std::uint8_t> gray, int max_side) {
  const int side = std::max(gray.width, gray.height);
  if (max_side <= 0 || side <= max_side) return {};
  const double s = double(max_side) / side;
  const int w = std::max(1, int(gray.width * s)), h = std::max(1, int(gray.height * s));
  Image<std::uint8_t> out(w, h);
  cv::Mat dst(h, w, CV_8UC1, out.data());
  cv::resize(as_mat(gray), dst, cv::Size(w, h), 0, 0, cv::INTER_AREA);
  return out;
}

Image<float> to_unit(const cv::Mat& u8) {
  Image<float> out(u8.cols, u8.rows);
  for (int y = 0; y < u8.rows; ++y)
    for (int x = 0; x < u8.cols; ++x) out(x, y) = float(u8.at<std::uint8_t>(y, x)) / 255.0f;
  return out;
}

}  // namespace

void DetectorOptions::validate() const {
  lines.validate();
  if (max_side < 0 || (max_side > 0 && max_side < 16))
    fail(ErrorKind::Usage, "max_side must be 0 (native) or >= 16, got " + std::to_string(max_side));
  if (!std::isfinite(min_length) || min_length < 0) fail(ErrorKind::Usage, "min_length must be >= 0");
  if (max_lines < 0) fail(ErrorKind::Usage, "max_lines must be >= 0");
  if (!std::isfinite(grad_fit_sigma) || grad_fit_sigma < 0 || grad_fit_sigma > 10)
    fail(ErrorKind::Usage, "grad_fit_sigma must be in [0, 10] px, got " + std::to_string(grad_fit_sigma));
  if (threads < 0 || threads > 1024) fail(ErrorKind::Usage, "threads must be in [0, 1024]");
  if (precision != "auto" && precision != "fp32" && precision != "fp16")
    fail(ErrorKind::Usage, "precision must be auto, fp32 or fp16, got '" + precision + "'");
  if (multiscale) {
    if (scales.empty() || scales.size() > 8) fail(ErrorKind::Usage, "multiscale needs 1 to 8 scales");
    for (double s : scales)
      if (!std::isfinite(s) || s < 0.25 || s > 4)
        fail(ErrorKind::Usage, "scales must lie in [0.25, 4], got " + std::to_string(s));
  }
}

void use_reference_pipeline(DetectorOptions& o) {
  o.df_fit = false;
  o.grad_fit = false;
  o.lines.nfa_sigma = 0;    // facts 4.3: pytlsd's gradient of the raw image
  o.lines.grad_thresh = 3;  // facts 3.2 step 3
  o.lines.filter_image_angle = false;
  o.lines.faint_edges = false;
  o.lines.faint_min_length = 0;
  o.lines.faint_min_score = 0;
  o.lines.valley_max_df = 0;
  o.extend_ends = false;
}

struct Detector::Impl {
  DetectorOptions opt;
  std::shared_ptr<const Model> model;
  std::unique_ptr<net::Backend> backend;
  std::string name;
  int tiles = 0;  // of the latest forward

  // The tiling of one forward under the memory budget (dlsd/net/tiling.hpp): one tile when it fits.
  net::TilePlan plan_for(ImageView<const float> x) const {
    uint64_t budget = opt.memory_limit ? opt.memory_limit : backend->default_memory_budget();
    if (budget == 0) budget = UINT64_MAX;
    return net::plan_tiles(x.width, x.height, budget,
                           [&](int w, int h) { return backend->memory_need(w, h); });
  }

  // One forward, in tiles when the image needs more memory than the budget.
  net::Fields run(ImageView<const float> x) {
    const net::TilePlan plan = plan_for(x);
    tiles = int(plan.tiles.size());
    return net::forward_tiled(*backend, x, plan);
  }

  // One forward at scale s of the processing image, resized back to its size (facts 1.6).
  net::Fields forward_at(const cv::Mat& u8, double s) {
    if (s == 1.0) return run(to_unit(u8).view());
    cv::Mat scaled;
    const int w = std::max(1, int(std::floor(u8.cols * s))), h = std::max(1, int(std::floor(u8.rows * s)));
    cv::resize(u8, scaled, cv::Size(w, h), 0, 0, cv::INTER_LINEAR);
    net::Fields f = run(to_unit(scaled).view());
    cv::Mat df, af;
    cv::resize(as_mat(f.df), df, u8.size(), 0, 0, cv::INTER_LINEAR);
    cv::resize(as_mat(f.af), af, u8.size(), 0, 0, cv::INTER_NEAREST);
    return {from_mat(df), from_mat(af)};
  }

  // The fused fields of every scale (opt.multiscale).
  net::Fields forward_multiscale(ImageView<const std::uint8_t> img) {
    const cv::Mat u8 = as_mat(img);
    std::vector<net::Fields> all;
    for (double s : opt.scales) all.push_back(forward_at(u8, s));
    // DF = mean over scales; AF = torch.median over scales, i.e. the lower middle value
    // (index (n - 1) / 2 of the sorted values; the min for two scales, facts 1.6 QUIRK).
    net::Fields out{Image<float>(img.width, img.height), Image<float>(img.width, img.height)};
    std::vector<float> v(all.size());
    for (std::size_t i = 0; i < out.df.size(); ++i) {
      double sum = 0;
      for (std::size_t k = 0; k < all.size(); ++k) {
        sum += all[k].df.data()[i];
        v[k] = all[k].af.data()[i];
      }
      std::nth_element(v.begin(), v.begin() + long((v.size() - 1) / 2), v.end());
      out.df.data()[i] = float(sum / double(all.size()));
      out.af.data()[i] = v[(v.size() - 1) / 2];
    }
    return out;
  }

  // The network stage of one image, begun and not yet ended: an image that is one forward is
  // submitted to the backend (collected by end(), so that the host is free meanwhile); tiled and
  // multiscale images run at once.
  struct Begun {
    DetectResult r;
    bool submitted = false;
    int64_t net_begin = 0, net_end = 0;  // steady clock; net_end only when not submitted
  };

  Begun begin(ImageView<const std::uint8_t> gray) {
    if (gray.empty()) fail(ErrorKind::Input, "detect: empty image");
    // Three 2x2 poolings need at least 8 x 8 pixels (PyTorch fails below that too).
    if (gray.width < 8 || gray.height < 8)
      fail(ErrorKind::Input, "detect: image " + std::to_string(gray.width) + "x" +
                                 std::to_string(gray.height) + " is smaller than the network's 8x8 minimum");
    Begun b;
    DetectResult& r = b.r;
    r.width = gray.width;
    r.height = gray.height;
    const int64_t t0 = steady_now_ns();
    r.processed = reduced_image(gray, opt.max_side);
    const ImageView<const std::uint8_t> img = r.processed.empty() ? gray : std::as_const(r.processed).view();
    r.scale = double(img.width) / gray.width;
    b.net_begin = steady_now_ns();
    r.timings.push_back({"resize", ns_to_ms(b.net_begin - t0)});
    r.timeline.push_back({"resize", t0, b.net_begin});
    if (opt.multiscale) {
      r.fields = forward_multiscale(img);
      r.tiles = tiles;
    } else {
      const Image<float> x = to_unit(as_mat(img));
      const net::TilePlan plan = plan_for(x.view());
      r.tiles = int(plan.tiles.size());
      if (plan.tiles.size() == 1) {
        backend->submit(x.view());
        b.submitted = true;
        return b;
      }
      r.fields = net::forward_tiled(*backend, x.view(), plan);
    }
    b.net_end = steady_now_ns();
    return b;
  }

  DetectResult end(Begun& b) {
    DetectResult r = std::move(b.r);
    if (!b.submitted) {
      r.timings.push_back({"network", ns_to_ms(b.net_end - b.net_begin)});
      r.timeline.push_back({"network", b.net_begin, b.net_end});
      return r;
    }
    net::ForwardResult f = backend->collect();
    r.fields = std::move(f.fields);
    r.timings.push_back({"network", ns_to_ms(steady_now_ns() - b.net_begin)});
    // The backend's split of the network stage (upload / unet / download, GPU timestamps),
    // reported as "network.<stage>".
    for (const auto& s : f.stages) r.timings.push_back({"network." + s.name, s.ms});
    r.timeline.insert(r.timeline.end(), f.timeline.begin(), f.timeline.end());
    return r;
  }

  // One image of a batch on its way through the pipeline (detect_batch).
  struct BatchItem {
    std::size_t index = 0;
    Image<std::uint8_t> img;
    TimeSpan load;
    std::optional<Begun> begun;  // the network stage, from begin() to end()
    DetectResult r;              // after end()
    std::exception_ptr error;
  };
};

Model::Model(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Model::~Model() = default;

std::shared_ptr<const Model> Model::load(const std::string& path) {
  auto impl = std::make_unique<Impl>();
  impl->path = path.empty() ? default_model_path() : path;
  impl->weights = net::load_weights(impl->path);
  return std::shared_ptr<const Model>(new Model(std::move(impl)));
}
const std::string& Model::path() const {
  return impl_->path;
}
bool Model::is_tiny() const {
  return impl_->weights.config.is_tiny();
}

Detector::Detector(const DetectorOptions& options) : Detector(options, nullptr) {}

Detector::Detector(const DetectorOptions& options, std::shared_ptr<const Model> model)
    : impl_(std::make_unique<Impl>()) {
  options.validate();
  impl_->opt = options;
  impl_->model = model ? std::move(model) : Model::load(options.weights);
  const net::Weights& w = impl_->model->impl().weights;
  impl_->opt.lines.r = w.config.r;
  impl_->opt.lines.frame_offset = w.frame == net::LineFrame::Pytlsd ? 0.5 : 0.0;
  impl_->backend = make_backend(w, options.device, options.threads, options.verbose, options.precision,
                                options.tuning_cache);
  impl_->backend->set_memory_budget(options.memory_limit);
  impl_->name = impl_->backend->name();
}

Detector::~Detector() = default;

void Detector::release_network_memory() {
  impl_->backend->release_memory();
}

const std::string& Detector::backend_name() const {
  return impl_->name;
}
const DetectorOptions& Detector::options() const {
  return impl_->opt;
}
std::shared_ptr<const Model> Detector::model() const {
  return impl_->model;
}

DetectResult Detector::fields(ImageView<const std::uint8_t> gray) {
  Impl::Begun b = impl_->begin(gray);
  return impl_->end(b);
}

void Detector::lines(ImageView<const std::uint8_t> gray, DetectResult& r) const {
  const auto& opt = impl_->opt;
  const int64_t begin_ns = steady_now_ns();
  auto t0 = Clock::now();
  // The processing-size image fields() made (or the input itself): never resized again.
  const ImageView<const std::uint8_t> img = r.processed.empty() ? gray : std::as_const(r.processed).view();
  if (img.width != r.fields.df.width() || img.height != r.fields.df.height())
    fail(ErrorKind::Internal, "Detector::lines: fields do not match the image");
  // The line options of this image: faint_min_score is a score at the input's resolution.
  detector::LineOptions lo = opt.lines;
  lo.faint_min_score =
      detector::faint_min_score_at(lo.faint_min_score, gray.width, gray.height, img.width, img.height);
  // Every plane of this image, made once; each stage below takes what it needs and the planes
  // are dropped as soon as no later stage reads them.
  const double fit_sigma = opt.grad_fit ? opt.grad_fit_sigma : -1.0;
  detector::Frame frame =
      detector::make_frame(img, r.fields.df.view(), r.fields.af.view(), lo, fit_sigma, opt.plane_log);
  r.timings.push_back({"gradient", ms_since(t0)});
  // Short faint segments are judged at their final segment when the steps below move them, and
  // at LSD's candidate otherwise; with refinement too, whose VP search must not see the ones
  // that would be dropped (LineOptions::faint_min_score).
  const bool moves = opt.df_fit || opt.grad_fit || opt.extend_ends;
  const detector::FieldLines fl =
      detector::lines_from_frame(frame, r.fields.df.view(), lo, moves && !opt.refine);
  frame.valley_angle = {};  // only the second LSD pass reads it
  if (lo.grad_nfa) frame.magnitude = {}, frame.angle = {};  // rescoring reads frame.nfa
  r.timings.push_back({"lsd", fl.ms_lsd});
  r.timings.push_back({"filter", fl.ms_filter});
  r.timings.push_back({"lines", ms_since(t0)});  // the whole CPU stage
  Segments segs = fl.lines;                      // in the fields' frame until the shift below
  if (opt.refine) refine_lines(frame.oriented.view(), r, segs);
  frame.oriented = {};
  if (opt.df_fit) fit_lines(r, segs);
  // A model trained in pytlsd's frame puts lines 0.5 px right of and below where they are: into
  // pixel centres before the steps that read the image's own gradient, which lives there.
  const double off = lo.frame_offset;
  auto shift = [](Segments& v, double d) {
    for (Segment& s : v) s = {s.x1 + d, s.y1 + d, s.x2 + d, s.y2 + d};
  };
  shift(segs, -off);
  for (auto& v : r.vps) v = {v[0] - off * v[2], v[1] - off * v[2], v[2]};
  if (opt.grad_fit) grad_fit_lines(frame.fit_view(), r, segs);
  // The ends last: extended before the gradient fit, the fit reads the corners' gradient too and
  // turns lines (synthetic Manhattan VP error with the 1 deg cap 0.27 -> 0.47 deg; docs/refine.md).
  const ImageView<const float> blurred = opt.grad_fit ? frame.fit_view() : frame.nfa.image();
  if (opt.extend_ends && !blurred.empty()) extend_lines(blurred, r, segs);
  frame.fit_image = {};
  // The score of the final segment on the gradient that validated LSD's (docs/detect.md "Scores").
  std::vector<double> score = fl.nfa;
  if (opt.refine || moves) {
    Segments in_fields = segs;
    shift(in_fields, off);
    score = detector::rescore(frame, fl, in_fields, lo);
  }
  // Pixel-centre coordinates: x_in + 0.5 = (x + 0.5) * (W_in / W_processed).
  const double sx = double(gray.width) / img.width, sy = double(gray.height) / img.height;
  auto to_input = [&](const Segment& s) {
    return Segment{(s.x1 + 0.5) * sx - 0.5, (s.y1 + 0.5) * sy - 0.5, (s.x2 + 0.5) * sx - 0.5,
                   (s.y2 + 0.5) * sy - 0.5};
  };
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < segs.size(); ++i)
    if (to_input(segs[i]).length() >= opt.min_length && detector::kept_after_rescore(fl, i, score))
      keep.push_back(i);
  if (opt.max_lines > 0 && int(keep.size()) > opt.max_lines) {
    const bool by_length = opt.rank == detector::Rank::Length;
    std::stable_sort(keep.begin(), keep.end(), [&](auto a, auto b) {
      return by_length ? segs[a].length() > segs[b].length() : score[a] > score[b];
    });
    keep.resize(std::size_t(opt.max_lines));
    std::sort(keep.begin(), keep.end());
  }
  const std::vector<int> vp_all = r.vp_index;
  r.lines.clear();
  r.scores.clear();
  r.vp_index.clear();
  for (auto i : keep) {
    r.lines.push_back(to_input(segs[i]));
    r.scores.push_back(score[i]);
    if (!vp_all.empty()) r.vp_index.push_back(vp_all[i]);
  }
  // A homogeneous VP (x, y, w) maps with the same centre-convention affine map.
  for (auto& v : r.vps)
    v = {(v[0] + 0.5 * v[2]) * sx - 0.5 * v[2], (v[1] + 0.5 * v[2]) * sy - 0.5 * v[2], v[2]};
  r.timeline.push_back({"cpu-stages", begin_ns, steady_now_ns()});
}

void Detector::refine_lines(ImageView<const float> oriented, DetectResult& r, Segments& segs) const {
  const auto t0 = Clock::now();
  refine::Options ro = refine::Options::line_refiner();  // the paper's lambdas, raw DF
  ro.use_vps = impl_->opt.refine_vps;
  ro.num_threads = impl_->opt.threads;
  const refine::Result res = refine::refine(r.fields.df.view(), oriented, segs, ro);
  segs = res.lines;
  r.vp_index = res.assignment;
  r.vps.clear();
  r.vps = res.vps;
  r.timings.push_back({"refine", ms_since(t0)});
}

void Detector::fit_lines(DetectResult& r, Segments& segs) const {
  const auto t0 = Clock::now();
  segs = refine::fit_to_distance_field(r.fields.df.view(), segs).lines;
  r.timings.push_back({"df-fit", ms_since(t0)});
}

void Detector::grad_fit_lines(ImageView<const float> fit_image, DetectResult& r, Segments& segs) const {
  const auto t0 = Clock::now();
  refine::GradFitOptions fo;
  fo.sigma = impl_->opt.grad_fit_sigma;  // the blur fit_image was made with (make_frame)
  segs = refine::fit_to_blurred_image(fit_image, segs, fo).lines;
  r.timings.push_back({"grad-fit", ms_since(t0)});
}

void Detector::extend_lines(ImageView<const float> blurred, DetectResult& r, Segments& segs) const {
  const auto t0 = Clock::now();
  segs = refine::extend_ends(blurred, r.fields.df.view(), impl_->opt.lines.frame_offset, segs).lines;
  r.timings.push_back({"extend", ms_since(t0)});
}

DetectResult Detector::detect(ImageView<const std::uint8_t> gray) {
  DetectResult r = fields(gray);
  lines(gray, r);
  return r;
}

void Detector::detect_batch(std::size_t count, const BatchLoad& load, const BatchDone& done, bool pipeline) {
  Impl& im = *impl_;
  using BatchItem = Impl::BatchItem;
  auto begin_item = [&](std::size_t i) {  // load, then start the network (calling thread)
    BatchItem it;
    it.index = i;
    try {
      it.load.name = "load";
      it.load.begin_ns = steady_now_ns();
      it.img = load(i);
      it.load.end_ns = steady_now_ns();
      it.begun = im.begin(std::as_const(it.img).view());
    } catch (...) {
      it.error = std::current_exception();
    }
    return it;
  };
  auto end_item = [&](BatchItem& it) {  // collect the network's fields (calling thread)
    if (it.error) return;
    try {
      it.r = im.end(*it.begun);
      it.r.timeline.insert(it.r.timeline.begin(), it.load);
    } catch (...) {
      it.error = std::current_exception();
    }
    it.begun.reset();
  };
  auto cpu_item = [this, &done](BatchItem it) {  // the CPU stages, then done()
    if (!it.error) try {
        lines(std::as_const(it.img).view(), it.r);
      } catch (...) {
        it.error = std::current_exception();
      }
    const ImageView<const std::uint8_t> img = std::as_const(it.img).view();
    if (it.error)
      done(it.index, img, nullptr, it.error);
    else
      done(it.index, img, &it.r, nullptr);
  };
  if (!pipeline) {
    for (std::size_t i = 0; i < count; ++i) {
      BatchItem it = begin_item(i);
      end_item(it);
      cpu_item(std::move(it));
    }
    return;
  }
  // Image i is loaded and submitted while the device still runs image i - 1; then image i - 1's
  // fields are collected (the device goes on with image i) and handed to the worker, which runs
  // its CPU stages while the device runs image i and the next iteration loads image i + 1.
  std::optional<BatchItem> in_flight;
  std::future<void> worker;
  for (std::size_t i = 0; i < count; ++i) {
    BatchItem next = begin_item(i);
    if (in_flight) {
      end_item(*in_flight);
      try {
        if (worker.valid()) worker.get();
      } catch (...) {
        try {  // leave the backend's queue empty
          if (next.begun && next.begun->submitted) im.backend->collect();
        } catch (...) {
        }
        throw;
      }
      worker = std::async(std::launch::async, cpu_item, std::move(*in_flight));
    }
    in_flight = std::move(next);
  }
  if (in_flight) end_item(*in_flight);
  if (worker.valid()) worker.get();
  if (in_flight) cpu_item(std::move(*in_flight));
}

}  // namespace dlsd
