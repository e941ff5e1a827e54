#include "dlsd/io/codec.hpp"
#include "dlsd/eval/report.hpp"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "dlsd/error.hpp"

namespace dlsd::eval {
namespace {

std::string fmt(double v, int prec = 3) {
  if (std::isnan(v)) return "n/a";
  char b[64];
  std::snprintf(b, sizeof b, "%.*f", prec, v);
  return b;
}

// (ostringstream rather than string operator+: GCC 12 raises a false -Wrestrict on the latter.)
std::string header(const std::vector<std::string>& names) {
  std::ostringstream h, s;
  h << "| metric |";
  s << "|---|";
  for (const auto& n : names) h << ' ' << n << " |", s << "---|";
  h << '\n' << s.str() << '\n';
  return h.str();
}

template <class R, class F>
std::string row(const std::string& label, const std::vector<R>& runs, F value, int prec = 3) {
  std::ostringstream r;
  r << "| " << label << " |";
  for (const R& d : runs) r << ' ' << fmt(value(d), prec) << " |";
  r << '\n';
  return r.str();
}

nlohmann::json arr(const std::array<double, 5>& a) {
  nlohmann::json j = nlohmann::json::array();
  for (double v : a) j.push_back(std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v));
  return j;
}

const cv::Scalar kColors[] = {{200, 80, 30},  {40, 40, 220}, {40, 160, 40}, {200, 40, 200},
                              {20, 150, 220}, {120, 120, 0}, {90, 90, 90},  {0, 0, 0}};

// One panel: curves (x, y) in [x0, x1] x [0, 1] inside `roi` of `img`.
void panel(cv::Mat& img, cv::Rect roi, const std::string& title, const std::string& xlabel,
           const std::vector<double>& xs, const std::vector<std::vector<double>>& ys,
           const std::vector<std::string>& names) {
  const int l = roi.x + 60, r = roi.x + roi.width - 20, t = roi.y + 40, b = roi.y + roi.height - 50;
  const double x0 = xs.front(), x1 = xs.back();
  auto X = [&](double x) { return int(std::lround(l + (x - x0) / (x1 - x0) * (r - l))); };
  auto Y = [&](double y) { return int(std::lround(b - y * (b - t))); };
  const auto font = cv::FONT_HERSHEY_SIMPLEX;
  cv::putText(img, title, {l, roi.y + 25}, font, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  for (int k = 0; k <= 10; k += 2) {
    const double y = k / 10.0;
    cv::line(img, {l, Y(y)}, {r, Y(y)}, {225, 225, 225}, 1);
    cv::putText(img, fmt(y, 1), {l - 40, Y(y) + 5}, font, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  }
  for (double x : xs) cv::putText(img, fmt(x, 0), {X(x) - 5, b + 20}, font, 0.45, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, xlabel, {(l + r) / 2 - 40, b + 42}, font, 0.5, {0, 0, 0}, 1, cv::LINE_AA);
  cv::rectangle(img, {l, t}, {r, b}, {0, 0, 0}, 1);
  for (std::size_t c = 0; c < ys.size(); ++c) {
    const cv::Scalar col = kColors[c % 8];
    for (std::size_t i = 0; i < xs.size(); ++i) {
      const double y = std::isnan(ys[c][i]) ? 0 : ys[c][i];
      cv::circle(img, {X(xs[i]), Y(y)}, 3, col, cv::FILLED, cv::LINE_AA);
      if (i > 0) {
        const double yp = std::isnan(ys[c][i - 1]) ? 0 : ys[c][i - 1];
        cv::line(img, {X(xs[i - 1]), Y(yp)}, {X(xs[i]), Y(y)}, col, 2, cv::LINE_AA);
      }
    }
    const int ly = b - 12 - 20 * int(ys.size() - 1 - c);  // legend bottom right
    cv::line(img, {r - 150, ly - 4}, {r - 130, ly - 4}, col, 2, cv::LINE_AA);
    cv::putText(img, names[c], {r - 125, ly}, font, 0.45, col, 1, cv::LINE_AA);
  }
}

void save_png(const std::string& path, const cv::Mat& img) { io::codec::write(path, img); }

}  // namespace

std::string markdown_table(const ProtocolRun& run) {
  std::vector<std::string> names;
  for (const auto& d : run.runs) names.push_back(d.detector);
  const int n = run.runs.empty() ? 0 : run.runs.front().agg.n_pairs;
  std::ostringstream title;
  title << "### " << run.dataset << " / " << run.variant << " (" << n << " pairs)\n\n";
  std::string s = title.str() + header(names);
  const auto& R = run.runs;
  s += row("Struct-Rep@1 ↑", R, [](const DetectorRun& d) { return d.agg.struct_rep[0]; });
  s += row("Struct-Rep@3 ↑", R, [](const DetectorRun& d) { return d.agg.struct_rep[2]; });
  s += row("Struct-LE@50 ↓", R, [](const DetectorRun& d) { return d.agg.struct_loc[2]; });
  s += row("Orth-Rep@1 ↑", R, [](const DetectorRun& d) { return d.agg.orth_rep[0]; });
  s += row("Orth-Rep@3 ↑", R, [](const DetectorRun& d) { return d.agg.orth_rep[2]; });
  s += row("Orth-LE@50 ↓", R, [](const DetectorRun& d) { return d.agg.orth_loc[2]; });
  if (!R.empty() && !std::isnan(R.front().h_score))
    s += row("H estim. ↑", R, [](const DetectorRun& d) { return d.h_score; });
  if (!R.empty() && !std::isnan(R.front().h_score_image1))
    s += row("H estim. (LBD on image 1) ↑", R, [](const DetectorRun& d) { return d.h_score_image1; });
  s += row(
      "lines/image", R, [](const DetectorRun& d) { return d.agg.num_lines; }, 1);
  s += row(
      "time (ms/image)", R, [](const DetectorRun& d) { return d.ms_per_image; }, 1);
  return s;
}

std::string markdown_vp_table(const std::vector<VpRun>& runs) {
  std::vector<std::string> names;
  for (const auto& r : runs) names.push_back(r.detector);
  const int n = runs.empty() ? 0 : runs.front().n_images;
  std::ostringstream title;
  title << "### York Urban VPs (" << n << " images)\n\n";
  std::string s = title.str() + header(names);
  auto line = [&](const std::string& label, auto f, int prec = 3) { s += row(label, runs, f, prec); };
  line(
      "VP error (deg) ↓", [](const VpRun& r) { return r.mean_error_deg; }, 2);
  line(
      "VP error, median over GT VPs (deg) ↓", [](const VpRun& r) { return r.median_error_deg; }, 2);
  line(
      "VP error, mean over GT VPs, missed = 90 (deg) ↓",
      [](const VpRun& r) { return r.mean_error_miss90_deg; }, 2);
  line("VP AUC ↑", [](const VpRun& r) { return r.auc; });
  for (std::size_t t : {0u, 2u, 4u, 9u})
    line(std::string("consistency@").append(fmt(kConsistencyTolerances[t], 0)).append("px ↑"),
         [t](const VpRun& r) { return r.consistency[t]; });
  line(
      "VPs/image", [](const VpRun& r) { return r.vps_per_image; }, 1);
  return s;
}

nlohmann::json to_json(const ProtocolRun& run, bool per_pair) {
  nlohmann::json j;
  j["dataset"] = run.dataset;
  j["variant"] = run.variant;
  j["rep_thresholds_px"] = kRepThresholds;
  j["loc_counts"] = kLocCounts;
  for (const DetectorRun& d : run.runs) {
    nlohmann::json r;
    r["n_pairs"] = d.agg.n_pairs;
    r["num_lines"] = d.agg.num_lines;
    r["struct_rep"] = arr(d.agg.struct_rep);
    r["struct_loc_error"] = arr(d.agg.struct_loc);
    r["orth_rep"] = arr(d.agg.orth_rep);
    r["orth_loc_error"] = arr(d.agg.orth_loc);
    r["H_estim"] = std::isnan(d.h_score) ? nlohmann::json(nullptr) : nlohmann::json(d.h_score);
    r["H_estim_lbd_image1"] =
        std::isnan(d.h_score_image1) ? nlohmann::json(nullptr) : nlohmann::json(d.h_score_image1);
    r["ms_per_image"] = d.ms_per_image;
    if (per_pair) {
      for (const PairSummary& p : d.pairs) {
        nlohmann::json q;
        q["name"] = p.name;
        q["n_lines"] = {p.n_lines0, p.n_lines1};
        q["n_common"] = {p.n_common0, p.n_common1};
        q["n_matches"] = {{"struct", p.struct_matches}, {"orth", p.orth_matches}};
        q["struct_rep"] = arr(p.struct_rep);
        q["orth_rep"] = arr(p.orth_rep);
        q["struct_loc_error"] = arr(p.struct_loc);
        q["orth_loc_error"] = arr(p.orth_loc);
        auto hj = [](const HEstimate& h) {
          return nlohmann::json{{"correct", h.correct},
                                {"lbd_matches", h.n_matches},
                                {"inliers", h.n_inliers},
                                {"corner_error", h.corner_error}};
        };
        q["H"] = hj(p.h);
        q["H_lbd_image1"] = hj(p.h_image1);
        r["pairs"].push_back(q);
      }
    }
    j["detectors"][d.detector] = r;
  }
  return j;
}

nlohmann::json to_json(const std::vector<VpRun>& runs) {
  nlohmann::json j;
  j["consistency_tolerances_px"] = kConsistencyTolerances;
  for (const VpRun& r : runs)
    j["detectors"][r.detector] = {{"n_images", r.n_images},
                                  {"vp_error_deg", r.mean_error_deg},
                                  {"median_error_deg", r.median_error_deg},
                                  {"mean_error_miss90_deg", r.mean_error_miss90_deg},
                                  {"auc", r.auc},
                                  {"recall_0_to_10deg", r.recall},
                                  {"consistency", r.consistency},
                                  {"vps_per_image", r.vps_per_image}};
  return j;
}

void plot_repeatability(const ProtocolRun& run, const std::string& png_path) {
  cv::Mat img(420, 1000, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<std::string> names;
  std::vector<std::vector<double>> s, o;
  for (const DetectorRun& d : run.runs) {
    names.push_back(d.detector);
    s.emplace_back(d.agg.struct_rep.begin(), d.agg.struct_rep.end());
    o.emplace_back(d.agg.orth_rep.begin(), d.agg.orth_rep.end());
  }
  const std::vector<double> xs(kRepThresholds.begin(), kRepThresholds.end());
  const std::string tag = std::string(run.dataset).append(" / ").append(run.variant);
  panel(img, {0, 0, 500, 420}, std::string("Struct rep., ").append(tag), "threshold (px)", xs, s, names);
  panel(img, {500, 0, 500, 420}, std::string("Orth rep., ").append(tag), "threshold (px)", xs, o, names);
  save_png(png_path, img);
}

void plot_vp_consistency(const std::vector<VpRun>& runs, const std::string& png_path) {
  cv::Mat img(420, 560, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<std::string> names;
  std::vector<std::vector<double>> c;
  for (const VpRun& r : runs) names.push_back(r.detector), c.push_back(r.consistency);
  panel(img, {0, 0, 560, 420}, "VP consistency, York Urban", "tolerance (px)", kConsistencyTolerances, c,
        names);
  save_png(png_path, img);
}

}  // namespace dlsd::eval
