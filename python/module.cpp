// deeplsd_vk._core: the pybind11 binding of the detector, LSD and refinement (docs/python.md).
// Arrays arrive here already checked and converted by the Python layer (deeplsd_vk/__init__.py):
// C-contiguous uint8 gray images, float32 fields and float64 segments, so this file only wraps
// them in views and hands results back as new numpy arrays. The GIL is released while computing.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <mutex>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "dlsd/detector/detector.hpp"
#include "dlsd/error.hpp"
#include "dlsd/fields/orientation.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/log.hpp"
#include "dlsd/lsd/lsd.hpp"
#include "dlsd/refine/df_fit.hpp"
#include "dlsd/refine/grad_fit.hpp"
#include "dlsd/refine/refine.hpp"

namespace py = pybind11;
using namespace dlsd;

namespace {

using U8Array = py::array_t<std::uint8_t, py::array::c_style>;
using F32Array = py::array_t<float, py::array::c_style>;
using F64Array = py::array_t<double, py::array::c_style>;

ImageView<const std::uint8_t> gray_view(const U8Array& a) {
  if (a.ndim() != 2) throw Error(ErrorKind::Usage, "expected a 2-D gray image");
  return {a.data(), int(a.shape(1)), int(a.shape(0))};
}
ImageView<const float> f32_view(const F32Array& a, const char* what) {
  if (a.ndim() != 2) throw Error(ErrorKind::Usage, std::string(what) + " must be 2-D");
  return {a.data(), int(a.shape(1)), int(a.shape(0))};
}
F32Array to_array(const Image<float>& img) {
  F32Array out({py::ssize_t(img.height()), py::ssize_t(img.width())});
  std::memcpy(out.mutable_data(), img.data(), img.size() * sizeof(float));
  return out;
}
Segments to_segments(const F64Array& a) {  // N x 4 (x1, y1, x2, y2)
  if (a.ndim() != 2 || a.shape(1) != 4) throw Error(ErrorKind::Usage, "lines must be N x 4 or N x 2 x 2");
  Segments s(std::size_t(a.shape(0)));
  for (std::size_t i = 0; i < s.size(); ++i) {
    const double* p = a.data() + 4 * i;
    s[i] = {p[0], p[1], p[2], p[3]};
  }
  return s;
}
F64Array from_segments(const Segments& s) {
  F64Array out({py::ssize_t(s.size()), py::ssize_t(4)});
  double* p = out.mutable_data();
  for (const auto& l : s) *p++ = l.x1, *p++ = l.y1, *p++ = l.x2, *p++ = l.y2;
  return out;
}

// The detector's keyword options: one entry per DetectorOptions field (a new field is one more
// line here). Names follow the CLI's flags (--grad-thresh -> grad_thresh; --no-X -> X=False).
struct OptionField {
  std::function<void(DetectorOptions&, py::handle)> set;
  std::function<py::object(const DetectorOptions&)> get;
};
template <class T, class M>
OptionField field(M DetectorOptions::*group, T M::*member) {
  return {[=](DetectorOptions& o, py::handle v) { (o.*group).*member = v.cast<T>(); },
          [=](const DetectorOptions& o) { return py::cast((o.*group).*member); }};
}
template <class T>
OptionField field(T DetectorOptions::*member) {
  return {[=](DetectorOptions& o, py::handle v) { o.*member = v.cast<T>(); },
          [=](const DetectorOptions& o) { return py::cast(o.*member); }};
}
const std::map<std::string, OptionField>& option_fields() {
  static const std::map<std::string, OptionField> fields = {
      {"grad_thresh", field(&DetectorOptions::lines, &detector::LineOptions::grad_thresh)},
      {"grad_nfa", field(&DetectorOptions::lines, &detector::LineOptions::grad_nfa)},
      {"nfa_sigma", field(&DetectorOptions::lines, &detector::LineOptions::nfa_sigma)},
      {"faint_edges", field(&DetectorOptions::lines, &detector::LineOptions::faint_edges)},
      {"faint_min_length", field(&DetectorOptions::lines, &detector::LineOptions::faint_min_length)},
      {"faint_min_score", field(&DetectorOptions::lines, &detector::LineOptions::faint_min_score)},
      {"valley_max_df", field(&DetectorOptions::lines, &detector::LineOptions::valley_max_df)},
      {"filter_image_angle", field(&DetectorOptions::lines, &detector::LineOptions::filter_image_angle)},
      {"filtering",
       {[](DetectorOptions& o, py::handle v) {
          o.lines.filtering = detector::parse_filtering(v.cast<std::string>());
        },
        [](const DetectorOptions& o) {
          return py::cast(std::string(detector::to_string(o.lines.filtering)));
        }}},
      {"multiscale", field(&DetectorOptions::multiscale)},
      {"scales", field(&DetectorOptions::scales)},
      {"max_side", field(&DetectorOptions::max_side)},
      {"min_length", field(&DetectorOptions::min_length)},
      {"max_lines", field(&DetectorOptions::max_lines)},
      {"rank",
       {[](DetectorOptions& o, py::handle v) { o.rank = detector::parse_rank(v.cast<std::string>()); },
        [](const DetectorOptions& o) {
          return py::cast(std::string(o.rank == detector::Rank::Length ? "length" : "score"));
        }}},
      {"memory_limit", field(&DetectorOptions::memory_limit)},
      {"threads", field(&DetectorOptions::threads)},
      {"refine", field(&DetectorOptions::refine)},
      {"refine_vps", field(&DetectorOptions::refine_vps)},
      {"df_fit", field(&DetectorOptions::df_fit)},
      {"grad_fit", field(&DetectorOptions::grad_fit)},
      {"extend_ends", field(&DetectorOptions::extend_ends)},
      {"verbose", field(&DetectorOptions::verbose)},
  };
  return fields;
}

DetectorOptions make_options(const std::string& weights, const std::string& device, const py::dict& kw) {
  DetectorOptions o;
  o.max_side = 4096;  // the CLI's default (cmd_detect.cpp), so that both give the same lines
  o.weights = weights;
  o.device = device;
  // reference_pipeline=True is the CLI's --reference-pipeline, a preset of df_fit, grad_fit,
  // extend_ends, nfa_sigma, grad_thresh, filter_image_angle, faint_edges, faint_min_length,
  // faint_min_score and valley_max_df: applied first, so that other keywords override it
  // (Detector.reference(**options)); options() reports the values.
  if (kw.contains("reference_pipeline")) {
    const py::handle v = kw["reference_pipeline"];
    if (!py::isinstance<py::bool_>(v))
      throw py::type_error("Detector(): bad type for option 'reference_pipeline': " +
                           std::string(py::str(py::type::of(v))));
    if (v.cast<bool>()) use_reference_pipeline(o);
  }
  for (auto [k, v] : kw) {
    const std::string name = k.cast<std::string>();
    if (name == "reference_pipeline") continue;
    const auto it = option_fields().find(name);
    if (it == option_fields().end())
      throw py::type_error("Detector() got an unexpected keyword argument '" + name + "'");
    try {
      it->second.set(o, v);
    } catch (const py::cast_error&) {
      throw py::type_error("Detector(): bad type for option '" + name +
                           "': " + std::string(py::str(py::type::of(v))));
    }
  }
  o.validate();
  return o;
}

class PyDetector {
 public:
  PyDetector(const std::string& weights, const std::string& device, const py::dict& kw) {
    const DetectorOptions o = make_options(weights, device, kw);
    py::gil_scoped_release nogil;
    det_ = std::make_unique<Detector>(o);
  }
  py::tuple detect(const U8Array& gray, bool want_fields) {
    const auto view = gray_view(gray);
    DetectResult r;
    {
      py::gil_scoped_release nogil;
      std::lock_guard lock(mutex_);  // a Detector is single-threaded; Python threads may share one
      r = det_->detect(view);
    }
    F32Array lines({py::ssize_t(r.lines.size()), py::ssize_t(2), py::ssize_t(2)});
    F32Array scores({py::ssize_t(r.scores.size())});
    float* l = lines.mutable_data();
    for (std::size_t i = 0; i < r.lines.size(); ++i) {
      const auto& s = r.lines[i];
      *l++ = float(s.x1), *l++ = float(s.y1), *l++ = float(s.x2), *l++ = float(s.y2);
      scores.mutable_data()[i] = float(r.scores[i]);
    }
    if (!want_fields) return py::make_tuple(lines, scores, py::none(), py::none());
    return py::make_tuple(lines, scores, to_array(r.fields.df), to_array(r.fields.af));
  }
  py::dict options() const {
    py::dict d;
    d["weights"] = det_->model()->path();
    d["device"] = det_->options().device;
    for (const auto& [name, f] : option_fields()) d[py::str(name)] = f.get(det_->options());
    return d;
  }
  std::string backend() const { return det_->backend_name(); }

 private:
  std::unique_ptr<Detector> det_;
  std::mutex mutex_;
};

U8Array rgb_to_gray(const U8Array& rgb) {
  if (rgb.ndim() != 3 || rgb.shape(2) != 3) throw Error(ErrorKind::Usage, "expected H x W x 3");
  U8Array out({rgb.shape(0), rgb.shape(1)});
  const cv::Mat src(int(rgb.shape(0)), int(rgb.shape(1)), CV_8UC3, const_cast<std::uint8_t*>(rgb.data()));
  cv::Mat dst(int(rgb.shape(0)), int(rgb.shape(1)), CV_8UC1, out.mutable_data());
  cv::cvtColor(src, dst, cv::COLOR_RGB2GRAY);
  return out;
}

F32Array run_lsd(const F32Array& img, const lsd::Options& o, const F32Array* norm, const F32Array* angle,
                 bool classic) {
  const auto view = f32_view(img, "img");
  lsd::Result r;
  {
    py::gil_scoped_release nogil;
    if (norm)
      r = lsd::detect(view, lsd::GradientField{f32_view(*norm, "gradnorm"), f32_view(*angle, "gradangle")},
                      o);
    else
      r = lsd::detect(view, o);
  }
  const py::ssize_t cols = classic ? 7 : 5;
  F32Array out({py::ssize_t(r.lines.size()), cols});
  float* p = out.mutable_data();
  for (const auto& d : r.lines) {
    *p++ = float(d.seg.x1), *p++ = float(d.seg.y1), *p++ = float(d.seg.x2), *p++ = float(d.seg.y2);
    if (classic) *p++ = float(d.width);
    *p++ = float(d.p);  // pytlsd's column 4 is p, not -log10(NFA) (deeplsd-facts.md 4.1)
    if (classic) *p++ = float(d.log_nfa);
  }
  return out;
}

// Python exception classes by error kind; created in PYBIND11_MODULE.
PyObject* g_usage = nullptr;
PyObject* g_input = nullptr;
PyObject* g_device = nullptr;
PyObject* g_internal = nullptr;

PyObject* new_exception(py::module_& m, const char* name, PyObject* base_a, PyObject* base_b,
                        const char* doc) {
  py::object bases =
      base_b ? py::make_tuple(py::handle(base_a), py::handle(base_b)) : py::make_tuple(py::handle(base_a));
  const std::string qual = std::string("deeplsd_vk.") + name;
  PyObject* t = PyErr_NewExceptionWithDoc(qual.c_str(), doc, bases.ptr(), nullptr);
  if (!t) throw py::error_already_set();
  m.add_object(name, py::handle(t));
  return t;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "DeepLSD-VK native core; use the deeplsd_vk package (docs/python.md).";
  // The library's messages (dlsd/log.hpp) go to stderr as from the CLI, without the GIL (they
  // may come from worker threads while Python waits); docs/python.md.
  dlsd::set_log_callback(
      [](dlsd::LogLevel, const std::string& msg) { std::fputs((msg + "\n").c_str(), stderr); });
  PyObject* base = new_exception(m, "Error", PyExc_Exception, nullptr, "Base of every deeplsd_vk error.");
  g_usage = new_exception(m, "UsageError", base, PyExc_ValueError, "A bad option or parameter value.");
  g_input = new_exception(m, "InputError", base, PyExc_ValueError,
                          "Invalid input: an image, weights file or array.");
  g_device =
      new_exception(m, "DeviceError", base, PyExc_RuntimeError, "The compute device is missing or failed.");
  g_internal =
      new_exception(m, "InternalError", base, PyExc_RuntimeError, "A bug: an invariant did not hold.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const Error& e) {
      PyObject* t = e.kind() == ErrorKind::Usage    ? g_usage
                    : e.kind() == ErrorKind::Input  ? g_input
                    : e.kind() == ErrorKind::Device ? g_device
                                                    : g_internal;
      PyErr_SetString(t, e.what());
    }
  });

  py::class_<PyDetector>(m, "Detector")
      .def(py::init<const std::string&, const std::string&, const py::dict&>())
      .def("detect", &PyDetector::detect)
      .def("options", &PyDetector::options)
      .def_property_readonly("backend", &PyDetector::backend);
  m.def("option_names", [] {
    std::vector<std::string> names;
    for (const auto& kv : option_fields()) names.push_back(kv.first);
    return names;
  });
  m.def("rgb_to_gray", &rgb_to_gray);
  m.def("default_model_path", &default_model_path);
  m.def("imread", [](const std::string& path) {
    const Image<std::uint8_t> g = io::load_gray(path);
    U8Array out({py::ssize_t(g.height()), py::ssize_t(g.width())});
    std::memcpy(out.mutable_data(), g.data(), g.size());
    return out;
  });

  m.def("lsd", [](const F32Array& img, double scale, double sigma_scale, double density_th,
                  std::optional<F32Array> norm, std::optional<F32Array> angle, bool grad_nfa) {
    lsd::Options o = lsd::pytlsd_options(grad_nfa);
    o.scale = scale, o.sigma_scale = sigma_scale, o.density_th = density_th;
    o.coords = lsd::Coords::Native;  // pytlsd's own: raw / scale, no +0.5
    lsd::validate(o);
    return run_lsd(img, o, norm ? &*norm : nullptr, angle ? &*angle : nullptr, false);
  });
  m.def("lsd_classic", [](const F32Array& img, double scale, double sigma_scale, double quant, double ang_th,
                          double log_eps, double density_th, int n_bins) {
    lsd::Options o;  // Variant::Ipol16, LSD 1.6's output convention (+0.5)
    o.scale = scale, o.sigma_scale = sigma_scale, o.quant = quant, o.ang_th = ang_th;
    o.log_eps = log_eps, o.density_th = density_th, o.n_bins = n_bins;
    o.coords = lsd::Coords::Native;
    lsd::validate(o);
    return run_lsd(img, o, nullptr, nullptr, true);
  });

  m.def("refine",
        [](const F64Array& lines, std::optional<U8Array> gray, const F32Array& df, const F32Array& af,
           const std::string& preset, bool use_vps, std::optional<double> lambda_df,
           std::optional<double> lambda_angle, std::optional<double> lambda_vp, double vp_threshold,
           bool df_fit, bool grad_fit, int threads, std::uint64_t seed) {
          if (preset != "refiner" && preset != "deeplsd")
            throw Error(ErrorKind::Usage, "preset must be 'refiner' or 'deeplsd', got '" + preset + "'");
          refine::Options o =
              preset == "refiner" ? refine::Options::line_refiner() : refine::Options::deeplsd_optimize();
          if (lambda_df) o.lambda_df = *lambda_df;
          if (lambda_angle) o.lambda_angle = *lambda_angle;
          if (lambda_vp) o.lambda_vp = *lambda_vp;
          o.use_vps = use_vps, o.vp_threshold = vp_threshold, o.num_threads = threads, o.vp.seed = seed;
          const Segments segs = to_segments(lines);
          const auto dfv = f32_view(df, "df"), afv = f32_view(af, "af");
          ImageView<const std::uint8_t> g;
          if (gray) g = gray_view(*gray);
          if (grad_fit && g.empty()) throw Error(ErrorKind::Usage, "grad_fit needs the image");
          refine::Result r;
          {
            py::gil_scoped_release nogil;
            Image<float> oriented;
            ImageView<const float> angle = afv;
            if (!g.empty()) {  // as the CLI and DeepLSD's wrappers (facts 7.1)
              oriented = fields::oriented_level_angle(afv, g, false);
              angle = oriented.view();
            }
            r = refine::refine(dfv, angle, segs, o);
            if (df_fit) r.lines = refine::fit_to_distance_field(dfv, r.lines).lines;
            if (grad_fit) r.lines = refine::fit_to_image_gradient(g, r.lines).lines;
          }
          py::list vps;
          for (const auto& v : r.vps) vps.append(py::make_tuple(v[0], v[1], v[2]));
          return py::make_tuple(from_segments(r.lines), py::array(py::cast(r.assignment)), vps);
        });

  m.def("vanishing_points",
        [](const F64Array& lines, double threshold, int min_support, int max_models, std::uint64_t seed) {
          refine::VpOptions o;
          o.threshold = threshold, o.min_support = min_support, o.max_models = max_models, o.seed = seed;
          const Segments segs = to_segments(lines);
          refine::VpResult r;
          {
            py::gil_scoped_release nogil;
            r = refine::detect_vps(segs, o);
          }
          F64Array vps({py::ssize_t(r.vps.size()), py::ssize_t(3)});
          for (std::size_t i = 0; i < r.vps.size(); ++i)
            for (int k = 0; k < 3; ++k) vps.mutable_data()[3 * i + std::size_t(k)] = r.vps[i][std::size_t(k)];
          return py::make_tuple(vps, py::array(py::cast(r.assignment)));
        });
}
