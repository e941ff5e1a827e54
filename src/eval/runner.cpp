#include "dlsd/eval/runner.hpp"

#include <algorithm>
#include <chrono>
#include <limits>
#include <numeric>

#include "dlsd/error.hpp"
#include "dlsd/eval/lbd.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/refine/vp.hpp"

namespace dlsd::eval {
namespace {

using Clock = std::chrono::steady_clock;

Segments keep_longer(Segments s, double min_length) {
  if (min_length <= 0) return s;
  std::erase_if(s, [&](const Segment& l) { return !(l.length() > min_length); });
  return s;
}

HEstimate estimate_h(const EvalPair& p, const PairMetrics& m, const RunOptions& opt, bool on_image1) {
  const ImageSize size0{p.img0.width(), p.img0.height()};
  const CommonLines& c = m.common;
  if (c.lines0.empty() || c.lines1.empty()) return {};
  const LineDescriptors d0 = lbd_describe(p.img0.view(), c.lines0);
  const Segments lines1_img1 = warp_segments(p.H, c.lines1);
  const LineDescriptors d1 =
      on_image1 ? lbd_describe(p.img1.view(), lines1_img1) : lbd_describe(p.img0.view(), c.lines1);
  Segments a, b;
  for (auto [i, j] : match_descriptors(d0, d1)) {
    a.push_back(c.lines0[std::size_t(i)]);
    b.push_back(lines1_img1[std::size_t(j)]);
  }
  return evaluate_homography(a, b, p.H, size0, opt.h_thresh, opt.ransac);
}

PairSummary summarize(const std::string& name, const PairMetrics& m, const HEstimate& h,
                      const HEstimate& h1) {
  PairSummary s;
  s.name = name;
  s.n_lines0 = m.n_lines0, s.n_lines1 = m.n_lines1;
  s.n_common0 = int(m.common.lines0.size()), s.n_common1 = int(m.common.lines1.size());
  s.struct_matches = int(m.structural.matches.size()), s.orth_matches = int(m.orthogonal.matches.size());
  s.struct_rep = m.structural.rep, s.struct_loc = m.structural.loc;
  s.orth_rep = m.orthogonal.rep, s.orth_loc = m.orthogonal.loc;
  s.h = h;
  s.h_image1 = h1;
  return s;
}

// aggregate() works on PairMetrics; rebuild the few fields it reads from the summaries.
AggregateMetrics aggregate_summaries(const std::vector<PairSummary>& ps) {
  std::vector<PairMetrics> pm;
  for (const PairSummary& s : ps) {
    PairMetrics m;
    m.n_lines0 = s.n_lines0, m.n_lines1 = s.n_lines1;
    m.structural.rep = s.struct_rep, m.structural.loc = s.struct_loc;
    m.orthogonal.rep = s.orth_rep, m.orthogonal.loc = s.orth_loc;
    m.structural.matches.resize(std::size_t(s.struct_matches));
    m.orthogonal.matches.resize(std::size_t(s.orth_matches));
    pm.push_back(std::move(m));
  }
  return aggregate(pm);
}

}  // namespace

ProtocolRun run_pairs(const std::string& dataset, const std::vector<PairSpec>& pairs,
                      const std::vector<NamedDetector>& detectors, const RunOptions& opt, const Tick& tick) {
  validate(opt.match);
  validate(opt.ransac);
  ProtocolRun run;
  run.dataset = dataset;
  run.variant = pairs.empty() ? "" : to_string(pairs.front().variant);
  run.seed = pairs.empty() ? 0 : pairs.front().seed;
  std::vector<double> total_ms(detectors.size(), 0.0);
  for (const NamedDetector& d : detectors) run.runs.push_back({d.name, {}, {}, 0, 0});
  for (const PairSpec& spec : pairs) {
    const EvalPair p = load_pair(spec);
    for (std::size_t k = 0; k < detectors.size(); ++k) {
      const auto t0 = Clock::now();
      Segments l0 = detectors[k].detect(p.img0.view(), p.name + "_0");
      Segments l1 = detectors[k].detect(p.img1.view(), p.name + "_1");
      total_ms[k] += std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      l0 = keep_longer(std::move(l0), p.min_length);
      l1 = keep_longer(std::move(l1), p.min_length);
      const PairMetrics m = evaluate_pair(l0, l1, p.H, {p.img0.width(), p.img0.height()}, opt.match);
      const HEstimate h = opt.h_estimation ? estimate_h(p, m, opt, false) : HEstimate{};
      const HEstimate h1 = opt.h_estimation_image1 ? estimate_h(p, m, opt, true) : HEstimate{};
      run.runs[k].pairs.push_back(summarize(p.name, m, h, h1));
    }
    if (tick) tick();
  }
  for (std::size_t k = 0; k < detectors.size(); ++k) {
    DetectorRun& r = run.runs[k];
    r.agg = aggregate_summaries(r.pairs);
    int correct = 0, correct1 = 0;
    for (const PairSummary& s : r.pairs) correct += s.h.correct, correct1 += s.h_image1.correct;
    const double n = double(r.pairs.size()), nan = std::numeric_limits<double>::quiet_NaN();
    r.h_score = opt.h_estimation && n > 0 ? correct / n : nan;
    r.h_score_image1 = opt.h_estimation_image1 && n > 0 ? correct1 / n : nan;
    r.ms_per_image = r.pairs.empty() ? 0 : total_ms[k] / (2.0 * double(r.pairs.size()));
  }
  return run;
}

VpEstimator default_vp_estimator(const VpSearch& search) {
  return [search](const Segments& segs) {
    refine::VpOptions o;
    o.threshold = 1.5;
    o.min_support = 2;
    o.max_angle_deg = search.max_angle_deg;
    o.seed = search.seed;
    o.merge_duplicates = search.merge_duplicates;
    o.length_weight = search.length_weight;
    std::vector<Vec3> out;
    if (segs.size() < 2) return out;
    for (const refine::Vp& v : refine::detect_vps(segs, o).vps) out.emplace_back(v[0], v[1], v[2]);
    return out;
  };
}

std::vector<VpRun> run_vp(const YorkUrbanSet& set, const std::vector<NamedDetector>& detectors,
                          const VpEstimator& estimate, const Tick& tick) {
  if (!estimate) fail(ErrorKind::Usage, "run_vp: no VP estimator (the refine module is not built)");
  std::vector<VpRun> runs(detectors.size());
  std::vector<std::vector<double>> all_err(detectors.size()), all_err90(detectors.size());
  for (std::size_t k = 0; k < detectors.size(); ++k) {
    runs[k].detector = detectors[k].name;
    runs[k].consistency.assign(kConsistencyTolerances.size(), 0.0);
  }
  for (const YorkUrbanImage& im : set.images) {
    const Image<std::uint8_t> img = io::load_gray(im.image_path);
    for (std::size_t k = 0; k < detectors.size(); ++k) {
      const std::vector<Vec3> vps = estimate(detectors[k].detect(img.view(), im.id));
      // One assignment: it does not depend on the clip, so the reference's clipped errors are
      // the unclipped ones capped at 10 (a miss: 90 -> 10).
      const std::vector<double> e90 = vp_errors(vps, im.yudplus_dirs, set.K, kVpErrorMissed);
      all_err90[k].insert(all_err90[k].end(), e90.begin(), e90.end());
      std::vector<double> e = e90;
      for (double& x : e) x = std::min(x, kVpErrorClip);
      runs[k].mean_error_deg +=
          std::accumulate(e.begin(), e.end(), 0.0) / double(std::max<std::size_t>(1, e.size()));
      all_err[k].insert(all_err[k].end(), e.begin(), e.end());
      const std::vector<double> c = vp_consistency(im.gt_lines, im.labels, vps, kConsistencyTolerances);
      for (std::size_t t = 0; t < c.size(); ++t) runs[k].consistency[t] += c[t];
      runs[k].vps_per_image += double(vps.size());
      ++runs[k].n_images;
    }
    if (tick) tick();
  }
  for (std::size_t k = 0; k < detectors.size(); ++k) {
    VpRun& r = runs[k];
    const double n = std::max(1, r.n_images);
    r.mean_error_deg /= n;
    r.vps_per_image /= n;
    for (double& c : r.consistency) c /= n;
    r.recall = vp_recall_curve(all_err[k]);
    r.auc = vp_auc(all_err[k]);
    r.median_error_deg = vp_median(all_err90[k]);
    r.mean_error_miss90_deg =
        all_err90[k].empty()
            ? 0.0
            : std::accumulate(all_err90[k].begin(), all_err90[k].end(), 0.0) / double(all_err90[k].size());
  }
  return runs;
}

}  // namespace dlsd::eval
