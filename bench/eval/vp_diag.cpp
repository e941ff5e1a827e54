// bench_vp_diag DIR [MAX_IMAGES] [IMAGE_ID]: why do some line sets give worse VPs than others
// (issue 23)? On a York Urban layout set (bench_make_manhattan's scenes, or yorkurban-val) and for
// each line set (our LSD; DeepLSD default, reference pipeline (nofit), --filtering off,
// --no-grad-nfa; and the default and nofit pipelines run on perfect DF/AF rasterized from the GT
// lines, "gtfields"), prints per image and the mean:
//  - the number of lines and their median length;
//  - the per-line angular deviation from the nearest GT VP (the angle between the segment and
//    the direction from its midpoint to the VP), as the length-weighted fraction of lines
//    within 0.25 / 1 / 3 deg, and the median deviation of the lines within 3 deg (precision);
//  - the "oracle" VP error: refine::fit_vp on the lines that lie within 1.5 px (d_VP) of each
//    GT VP, i.e. what the fit gives if the search finds the right inliers;
//  - the VP error of `deeplsd eval`'s estimator (refine::detect_vps, 1.5 px, support 2) for
//    RANSAC seeds 0-2 and angle caps 0 (the reference residual), 0.5, 0.75, 1 and 1.5 deg;
//  - the line length within 1.5 px (d_VP) of each GT VP and of none (clutter);
//  - the recall of the GT lines of each family: the fraction of their length covered by
//    segments within 1 px (both endpoints), and of family 3's lines shorter than 40 px.
// With IMAGE_ID, also every VP found on that image with its members' GT families.
// DLSD_DIAG_CACHE=DIR keeps the line sets there and reads them back on later runs (the VP stage
// can then be iterated on without detecting again). A diagnostic, not a test; the README's
// issue-23 section quotes it.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "dlsd/detector/detector.hpp"
#include "dlsd/eval/detectors.hpp"
#include "dlsd/eval/york_urban.hpp"
#include "dlsd/gt/rasterize.hpp"
#include "dlsd/io/image_io.hpp"
#include "dlsd/refine/vp.hpp"

using namespace dlsd;

namespace {

constexpr double kDeg = 180.0 / std::numbers::pi;

// Angle (deg, [0, 90]) between segment s and the direction from its midpoint to the VP v.
double deviation_deg(const Segment& s, const eval::Vec3& v) {
  const Point2 m = s.mid();
  const double tx = v.x() - v.z() * m.x, ty = v.y() - v.z() * m.y;
  const double ux = s.x2 - s.x1, uy = s.y2 - s.y1;
  const double c = std::abs(ux * ty - uy * tx), d = std::abs(ux * tx + uy * ty);
  return std::atan2(c, d) * kDeg;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Estimator variants: deeplsd eval's (threshold 1.5, support 2, seed 0), other seeds, other
// thresholds; the oracle column is last.
struct Variant {
  const char* name;
  double threshold;
  int min_support;
  std::uint64_t seed;
  int proposals;
  double max_angle = 0;
};
constexpr Variant kVariants[] = {
    {"eval", 1.5, 2, 0, 10},        {"seed1", 1.5, 2, 1, 10},         {"seed2", 1.5, 2, 2, 10},
    {"a0.5", 1.5, 2, 0, 10, 0.5},   {"a0.5s1", 1.5, 2, 1, 10, 0.5},   {"a0.5s2", 1.5, 2, 2, 10, 0.5},
    {"a0.75", 1.5, 2, 0, 10, 0.75}, {"a0.75s1", 1.5, 2, 1, 10, 0.75}, {"a0.75s2", 1.5, 2, 2, 10, 0.75},
    {"a1", 1.5, 2, 0, 10, 1.0},     {"a1s1", 1.5, 2, 1, 10, 1.0},     {"a1s2", 1.5, 2, 2, 10, 1.0},
    {"a1.5", 1.5, 2, 0, 10, 1.5},   {"a1.5s1", 1.5, 2, 1, 10, 1.5},   {"a1.5s2", 1.5, 2, 2, 10, 1.5}};
constexpr std::size_t kNv = std::size(kVariants);

double mean_error(const std::vector<eval::Vec3>& vps, const eval::YorkUrbanImage& im,
                  const eval::Intrinsics& K) {
  const auto e = eval::vp_errors(vps, im.yudplus_dirs, K);
  double m = 0;
  for (double x : e) m += x / double(e.size());
  return m;
}

struct Row {
  double n = 0, med_len = 0, w025 = 0, w1 = 0, w3 = 0, prec = 0, oracle = 0;
  std::array<double, kNv> err{};
  std::array<double, 4> fam{};  // total length within 1.5 px (d_VP) of GT VP 0, 1, 2; of none
  std::array<double, 4>
      rec{};  // GT line length covered (1 px, 2 deg) per GT family; GT family 3 lines < 40 px
};

Row analyse(const Segments& segs, const eval::YorkUrbanImage& im, const eval::Intrinsics& K) {
  Row r;
  r.n = double(segs.size());
  std::vector<double> len, dev_in;
  double wsum = 0;
  std::vector<eval::Vec3> gt;
  for (const auto& d : im.yudplus_dirs) gt.push_back(eval::vp_from_direction(d, K));
  std::vector<std::vector<int>> members(gt.size());
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    const double L = s.length();
    len.push_back(L);
    double best = 90;
    for (std::size_t k = 0; k < gt.size(); ++k) {
      best = std::min(best, deviation_deg(s, gt[k]));
      const refine::Vp v{gt[k].x(), gt[k].y(), gt[k].z()};
      if (refine::vp_residual(s, v) < 1.5) members[k].push_back(int(i));
    }
    {
      std::size_t bk = 3;
      double bd = 1.5;
      for (std::size_t k = 0; k < gt.size(); ++k) {
        const double dv = refine::vp_residual(s, {gt[k].x(), gt[k].y(), gt[k].z()});
        if (dv < bd) bd = dv, bk = k;
      }
      r.fam[std::min<std::size_t>(bk, 3)] += L;
    }
    wsum += L;
    r.w025 += best < 0.25 ? L : 0;
    r.w1 += best < 1 ? L : 0;
    r.w3 += best < 3 ? L : 0;
    if (best < 3) dev_in.push_back(best);
  }
  if (wsum > 0) r.w025 /= wsum, r.w1 /= wsum, r.w3 /= wsum;
  r.med_len = median(len);
  r.prec = median(dev_in);
  for (std::size_t k = 0; k < kNv; ++k) {
    refine::VpOptions o;
    o.threshold = kVariants[k].threshold;
    o.min_support = kVariants[k].min_support;
    o.seed = kVariants[k].seed;
    o.max_proposals = kVariants[k].proposals;
    o.max_angle_deg = kVariants[k].max_angle;
    o.merge_duplicates = false;  // as `deeplsd eval`
    std::vector<eval::Vec3> vps;
    if (segs.size() >= 2)
      for (const refine::Vp& v : refine::detect_vps(segs, o).vps) vps.emplace_back(v[0], v[1], v[2]);
    r.err[k] = mean_error(vps, im, K);
  }
  std::vector<eval::Vec3> fitted;
  for (const auto& m : members)
    if (m.size() >= 2) {
      const refine::Vp v = refine::fit_vp(segs, m);
      fitted.emplace_back(v[0], v[1], v[2]);
    }
  r.oracle = mean_error(fitted, im, K);
  // Recall of the GT lines: the fraction of each GT line's length covered by detected segments
  // whose endpoints lie within 1 px of it and whose direction is within 2 deg.
  std::array<double, 4> tot{};
  for (std::size_t g = 0; g < im.gt_lines.size(); ++g) {
    const int f = im.labels[g] - 1;
    if (f < 0 || f > 2) continue;
    const Segment& G = im.gt_lines[g];
    const double L = G.length();
    if (L <= 0) continue;
    const double ux = (G.x2 - G.x1) / L, uy = (G.y2 - G.y1) / L;
    std::vector<std::pair<double, double>> iv;
    for (const Segment& s : segs) {
      auto off = [&](double x, double y) { return std::abs(-(x - G.x1) * uy + (y - G.y1) * ux); };
      auto along = [&](double x, double y) { return (x - G.x1) * ux + (y - G.y1) * uy; };
      if (off(s.x1, s.y1) > 1 || off(s.x2, s.y2) > 1) continue;
      const double a = along(s.x1, s.y1), b = along(s.x2, s.y2);
      iv.push_back({std::max(0.0, std::min(a, b)), std::min(L, std::max(a, b))});
    }
    std::sort(iv.begin(), iv.end());
    double cov = 0, end = 0;
    for (auto [a, b] : iv) {
      a = std::max(a, end);
      if (b > a) cov += b - a, end = b;
    }
    r.rec[std::size_t(f)] += cov;
    tot[std::size_t(f)] += L;
    if (f == 2 && L < 40) r.rec[3] += cov, tot[3] += L;
  }
  for (std::size_t f = 0; f < 4; ++f) r.rec[f] = tot[f] > 0 ? r.rec[f] / tot[f] : 0;
  return r;
}

// Details of one line set on one image: every detected VP (eval's options) with its support,
// the GT VP nearest to it (angle) and the GT families of its members.
void dump(const Segments& segs, const eval::YorkUrbanImage& im, const eval::Intrinsics& K) {
  refine::VpOptions o;
  o.threshold = 1.5;
  o.min_support = 2;
  const refine::VpResult res = refine::detect_vps(segs, o);
  std::vector<eval::Vec3> gt;
  for (const auto& d : im.yudplus_dirs) gt.push_back(eval::vp_from_direction(d, K));
  for (std::size_t k = 0; k < res.vps.size(); ++k) {
    const eval::Vec3 v(res.vps[k][0], res.vps[k][1], res.vps[k][2]);
    const eval::Vec3 d = eval::direction_from_vp(v, K);
    std::printf("  vp %zu (%.1f, %.1f, %.4f):", k, v.x() / v.z(), v.y() / v.z(), v.z());
    for (const auto& g : im.yudplus_dirs)
      std::printf(" %.2f", std::acos(std::min(1.0, std::abs(d.dot(g.normalized())))) * kDeg);
    int sup = 0;
    std::array<double, 4> fam{};  // length per nearest GT family (within 3 deg), 3 = none
    for (std::size_t i = 0; i < segs.size(); ++i) {
      if (res.assignment[i] != int(k)) continue;
      ++sup;
      int best = 3;
      double bd = 3;
      for (std::size_t g = 0; g < gt.size(); ++g) {
        const double dv = deviation_deg(segs[i], gt[g]);
        if (dv < bd) bd = dv, best = int(g);
      }
      fam[std::size_t(best)] += segs[i].length();
    }
    std::printf(" | support %d, length per GT family %.0f %.0f %.0f none %.0f\n", sup, fam[0], fam[1], fam[2],
                fam[3]);
  }
  for (std::size_t g = 0; g < gt.size(); ++g)
    std::printf("  gt %zu (%.1f, %.1f, %.4f)\n", g, gt[g].x() / gt[g].z(), gt[g].y() / gt[g].z(), gt[g].z());
}

bool read_cache(const std::string& path, Segments& out) {
  std::ifstream f(path);
  if (!f) return false;
  Segment s;
  while (f >> s.x1 >> s.y1 >> s.x2 >> s.y2) out.push_back(s);
  return true;
}

void write_cache(const std::string& path, const Segments& segs) {
  std::ofstream f(path);
  f.precision(17);
  for (const Segment& s : segs) f << s.x1 << ' ' << s.y1 << ' ' << s.x2 << ' ' << s.y2 << '\n';
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: bench_vp_diag DIR [MAX_IMAGES] [IMAGE_ID: details]\n");
    return 1;
  }
  const eval::YorkUrbanSet set = eval::load_york_urban(argv[1]);
  const std::size_t max_images = argc > 2 ? std::size_t(std::atoi(argv[2])) : set.images.size();
  const eval::DetectorRegistry reg;
  const eval::NamedDetector lsd = reg.make("lsd");
  DetectorOptions def;
  def.device = "cpu";
  DetectorOptions nofit = def;
  use_reference_pipeline(nofit);
  DetectorOptions nofilter = def;
  nofilter.lines.filtering = detector::Filtering::Off;
  DetectorOptions nognfa = def;
  nognfa.lines.grad_nfa = false;
  Detector det(def), det_nofit(nofit, det.model()), det_nofilter(nofilter, det.model()),
      det_nognfa(nognfa, det.model());
  const char* names[] = {"lsd", "deeplsd", "nofit", "gtfields", "gtfields-nofit", "nofilter", "nognfa"};
  constexpr int kSets = 7;
  std::vector<Row> total(kSets);
  std::printf("| image | set | lines | med len | w<0.25deg | w<1deg | w<3deg | prec (deg) | oracle |");
  for (const Variant& v : kVariants) std::printf(" %s |", v.name);
  std::printf(
      " length to GT VP 1 2 3 / none | GT recall 1 2 3 (3 < 40 px) |\n|---|---|---|---|---|---|---|---|---|");
  for (std::size_t k = 0; k <= kNv + 1; ++k) std::printf("---|");
  std::printf("\n");
  auto print = [](const char* id, const char* name, const Row& x, double d) {
    std::printf("| %s | %s | %.0f | %.1f | %.3f | %.3f | %.3f | %.3f | %.2f |", id, name, x.n / d,
                x.med_len / d, x.w025 / d, x.w1 / d, x.w3 / d, x.prec / d, x.oracle / d);
    for (double e : x.err) std::printf(" %.2f |", e / d);
    std::printf(" %.0f %.0f %.0f / %.0f | %.2f %.2f %.2f %.2f |\n", x.fam[0] / d, x.fam[1] / d, x.fam[2] / d,
                x.fam[3] / d, x.rec[0] / d, x.rec[1] / d, x.rec[2] / d, x.rec[3] / d);
  };
  std::size_t n = 0;
  const std::string only = argc > 3 ? argv[3] : "";
  for (const auto& im : set.images) {
    if (!only.empty() && im.id != only) continue;
    if (n >= max_images) break;
    ++n;
    std::vector<Segments> sets(kSets);
    const char* cache = std::getenv("DLSD_DIAG_CACHE");  // line sets of an earlier run
    bool cached = cache != nullptr;
    for (int k = 0; k < kSets && cached; ++k)
      cached = read_cache(std::string(cache) + "/" + im.id + "_" + names[k] + ".txt", sets[std::size_t(k)]);
    if (!cached) {
      for (auto& v : sets) v.clear();
      const Image<std::uint8_t> img = io::load_gray(im.image_path);
      sets[0] = lsd.detect(img.view(), im.id);
      DetectResult r = det.fields(img.view());
      DetectResult r2 = r;
      det.lines(img.view(), r);
      sets[1] = r.lines;
      det_nofit.lines(img.view(), r2);
      sets[2] = r2.lines;
      // Perfect fields: the GT lines (box and window edges, clutter and partly visible edges
      // absent) rasterized as the model's DF (clipped at r = 5) and AF.
      const gt::Raster gtf =
          gt::rasterize(im.gt_lines, img.width(), img.height(), {5.0, gt::AngleMode::Segment});
      DetectResult g = r;
      g.fields.df = gtf.df;
      g.fields.af = gtf.af;
      DetectResult g2 = g;
      det.lines(img.view(), g);
      sets[3] = g.lines;
      det_nofit.lines(img.view(), g2);
      sets[4] = g2.lines;
      DetectResult r3 = r2, r4 = r2;
      det_nofilter.lines(img.view(), r3);
      sets[5] = r3.lines;
      det_nognfa.lines(img.view(), r4);
      sets[6] = r4.lines;
      if (cache)
        for (int k = 0; k < kSets; ++k)
          write_cache(std::string(cache) + "/" + im.id + "_" + names[k] + ".txt", sets[std::size_t(k)]);
    }
    for (int k = 0; k < kSets; ++k) {
      const Row x = analyse(sets[std::size_t(k)], im, set.K);
      print(im.id.c_str(), names[k], x, 1.0);
      if (!only.empty()) dump(sets[std::size_t(k)], im, set.K);
      Row& t = total[std::size_t(k)];
      t.n += x.n, t.med_len += x.med_len, t.w025 += x.w025, t.w1 += x.w1, t.w3 += x.w3, t.prec += x.prec;
      t.oracle += x.oracle;
      for (std::size_t v = 0; v < kNv; ++v) t.err[v] += x.err[v];
      for (std::size_t f = 0; f < 4; ++f) t.fam[f] += x.fam[f], t.rec[f] += x.rec[f];
    }
    std::fflush(stdout);
  }
  for (int k = 0; k < kSets; ++k)
    print("mean", names[k], total[std::size_t(k)], double(std::max<std::size_t>(1, n)));
  return 0;
}
