// Alternating line / VP refinement (facts 7.3-7.5), one small Ceres problem per segment.
#include "dlsd/refine/refine.hpp"

#include <Eigen/Dense>
#include <cmath>
#include <string>

#include "dlsd/error.hpp"
#include "dlsd/parallel.hpp"
#include "dlsd/refine/costs.hpp"

namespace dlsd::refine {

Options Options::line_refiner() {
  Options o;
  o.df_fourth_root = false;
  o.lambda_vp = 0.2;
  return o;
}

Options Options::deeplsd_optimize() {
  Options o;
  o.df_fourth_root = true;
  o.lambda_vp = 0.5;
  return o;
}

namespace {

void check_options(const Options& o) {
  auto bad = [](const std::string& what, double v) {
    fail(ErrorKind::Usage, "refine: " + what + ", got " + std::to_string(v));
  };
  auto weight = [&](const char* name, double v) {
    if (!(v >= 0) || !std::isfinite(v)) bad(std::string(name) + " must be a finite number >= 0", v);
  };
  weight("lambda_df", o.lambda_df);
  weight("lambda_angle", o.lambda_angle);
  weight("lambda_vp", o.lambda_vp);
  if (!(o.lambda_df > 0)) bad("lambda_df must be > 0 (the DF term defines the problem)", o.lambda_df);
  if (o.outer_iterations < 1 || o.outer_iterations > 1000)
    bad("outer_iterations must be in [1, 1000]", o.outer_iterations);
  if (o.max_solver_iterations < 0 || o.max_solver_iterations > 100000)
    bad("max_solver_iterations must be in [0, 100000]", o.max_solver_iterations);
  if (!(o.vp_threshold > 0) || !std::isfinite(o.vp_threshold))
    bad("vp_threshold must be > 0 px", o.vp_threshold);
  if (!std::isfinite(o.df_flat_above) || !std::isfinite(o.df_flat_value))
    bad("df_flat_* must be finite", o.df_flat_above);
  if (o.num_threads < 0 || o.num_threads > 1024) bad("num_threads must be in [0, 1024]", o.num_threads);
}

ceres::Solver::Options solver_options(int max_iterations) {
  ceres::Solver::Options so;  // Levenberg-Marquardt with Ceres' default tolerances (facts 7.4)
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.num_threads = 1;  // parallelism is across segments
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  return so;
}

// Levenberg-Marquardt for one 2-parameter block, following Ceres' trust-region minimizer with
// its LM strategy and default options (Jacobi scaling fixed at the start, radius 1e4, step
// accepted when the relative decrease > 1e-3, radius / max(1/3, 1 - (2 rho - 1)^3) on success,
// radius / mu with mu doubling on failure; function 1e-6 (relative), gradient 1e-10 and parameter
// 1e-8 tolerances), without a Ceres Problem per segment: the same iterates as ceres::Solve up to
// rounding, at a fraction of the set-up cost. Returns the number of iterations Ceres would report.
long solve_lm(const LineCost& cost, double* x, int max_iterations) {
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, 2, Eigen::RowMajor, 21 + 2, 2>;
  using Vec = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 21 + 2, 1>;
  const int m = cost.num_residuals();
  Vec f(m), fnew(m);
  Mat J(m, 2);
  double* jac[] = {J.data()};
  auto eval = [&](const double* xx, Vec& r, bool with_j) {
    const double* pp[] = {xx};
    return cost.Evaluate(pp, r.data(), with_j ? jac : nullptr);
  };
  if (!eval(x, f, true)) return 1;
  double c = 0.5 * f.squaredNorm();
  const Eigen::Vector2d scale = (1.0 + J.colwise().norm().array()).inverse().matrix().transpose();
  Eigen::Vector2d g = J.transpose() * f;  // gradient in the original parameters
  if (g.lpNorm<Eigen::Infinity>() <= 1e-10) return 1;
  double radius = 1e4, mu = 2.0;
  long iterations = 1;
  for (int it = 0; it < max_iterations; ++it) {
    ++iterations;
    const Mat Js = J * scale.asDiagonal();
    // min |Js d + f|^2 + |D d|^2 / radius, D^2 = clamp(diag(Js^T Js)), via QR of the stacked system.
    Eigen::Matrix<double, Eigen::Dynamic, 2, 0, 23, 2> A(m + 2, 2);
    Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 23, 1> b(m + 2);
    A.topRows(m) = Js;
    b.head(m) = -f;
    for (int k = 0; k < 2; ++k) {
      const double dg = std::clamp(Js.col(k).squaredNorm(), 1e-6, 1e32);
      A.row(m + k).setZero();
      A(m + k, k) = std::sqrt(dg / radius);
      b(m + k) = 0;
    }
    const Eigen::Vector2d step_s = A.householderQr().solve(b);
    const Eigen::Vector2d dx = scale.cwiseProduct(step_s);
    const Vec model = Js * step_s;
    const double model_change = -model.dot(f + 0.5 * model);
    const Eigen::Map<Eigen::Vector2d> xv(x);
    const double xnorm = xv.norm();
    if (dx.norm() <= 1e-8 * (xnorm + 1e-8)) break;  // parameter tolerance
    const Eigen::Vector2d xn = xv + dx;
    if (!eval(xn.data(), fnew, false)) {
      radius /= mu, mu *= 2;
      continue;
    }
    const double cn = 0.5 * fnew.squaredNorm();
    if (std::abs(c - cn) <= 1e-6 * c) break;  // function tolerance
    const double rho = (c - cn) / model_change;
    if (model_change > 0 && rho > 1e-3) {
      x[0] = xn[0], x[1] = xn[1];
      if (!eval(x, f, true)) break;
      c = 0.5 * f.squaredNorm();
      g = J.transpose() * f;
      const double t = 2 * rho - 1;
      radius = std::min(1e16, radius / std::max(1.0 / 3.0, 1.0 - t * t * t));
      mu = 2;
      if (g.lpNorm<Eigen::Infinity>() <= 1e-10) break;  // gradient tolerance
    } else {
      radius /= mu, mu *= 2;
      if (radius < 1e-32) break;
    }
  }
  return iterations;
}

// One 2-DOF solve (facts 7.3): centre and length from `cur`, theta from theta0, d from 0.
Segment solve_line(const Fields& f, const Segment& cur, double theta0, const Vp* vp, const Options& o,
                   const ceres::Solver::Options& so, long* iterations) {
  const double cx = 0.5 * (cur.x1 + cur.x2), cy = 0.5 * (cur.y1 + cur.y2), len = cur.length();
  double x[2] = {0.0, theta0};
  LineCost cost(f, cx, cy, len, o.lambda_df, o.lambda_angle, o.lambda_vp, vp);
  if (o.solver == LineSolver::Builtin) {
    *iterations = solve_lm(cost, x, so.max_num_iterations);
  } else {
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    problem.AddResidualBlock(&cost, nullptr, x);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    *iterations = long(summary.iterations.size());
  }
  const double ux = std::cos(x[1]), uy = std::sin(x[1]);
  const double mx = cx - x[0] * uy, my = cy + x[0] * ux, h = 0.5 * len;
  // The reference writes c' + (L/2) u first; we keep the input's endpoint order instead.
  const bool along = ux * (cur.x2 - cur.x1) + uy * (cur.y2 - cur.y1) >= 0;
  const double s = along ? 1.0 : -1.0;
  return {mx - s * h * ux, my - s * h * uy, mx + s * h * ux, my + s * h * uy};
}

// VP refit over its members (facts 7.5): d_VP with Cauchy(0.5) scaled by a length, on the sphere.
void refit_vp(Vp& v, int k, const Segments& lines, const std::vector<int>& lab, const Options& o,
              const ceres::Solver::Options& so) {
  ceres::Problem problem;
  const double quirk_len = std::size_t(k) < lines.size() ? lines[std::size_t(k)].length() : 1.0;
  for (std::size_t j = 0; j < lines.size(); ++j) {
    if (lab[j] != k) continue;
    const Segment& s = lines[j];
    const double w = o.reference_vp_weights ? quirk_len : s.length();
    auto* cost = new ceres::AutoDiffCostFunction<VpResidual, 1, 3>(
        new VpResidual{s.x1, s.y1, 0.5 * (s.x1 + s.x2), 0.5 * (s.y1 + s.y2)});
    problem.AddResidualBlock(
        cost, new ceres::ScaledLoss(new ceres::CauchyLoss(0.5), w, ceres::TAKE_OWNERSHIP), v.data());
  }
  if (problem.NumResidualBlocks() == 0) return;
  problem.SetManifold(v.data(), new ceres::SphereManifold<3>);
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);
}

Vp canonical(Vp v) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!(n > 0)) return v;
  const bool flip = std::abs(v[2]) > 1e-12 * n ? v[2] < 0 : (v[0] != 0 ? v[0] < 0 : v[1] < 0);
  for (double& c : v) c = (flip ? -c : c) / n;
  return v;
}

}  // namespace

Result refine(ImageView<const float> df, ImageView<const float> af, const Segments& segs, const Options& opt,
              const Initial& init) {
  check_options(opt);
  for (std::size_t i = 0; i < segs.size(); ++i) {
    const Segment& s = segs[i];
    if (!std::isfinite(s.x1) || !std::isfinite(s.y1) || !std::isfinite(s.x2) || !std::isfinite(s.y2))
      fail(ErrorKind::Input, "refine: segment " + std::to_string(i) + " has a non-finite coordinate");
  }
  const Fields fields(df, af, opt.df_fourth_root, opt.df_flat_above, opt.df_flat_value);
  std::vector<double> ori = init.orientations;
  if (ori.empty()) ori = line_orientations(af, segs);
  if (ori.size() != segs.size())
    fail(ErrorKind::Usage, "refine: Initial::orientations must have one angle per segment");

  Result res;
  res.lines = segs;
  res.assignment.assign(segs.size(), -1);
  if (opt.use_vps) {
    if (!init.vps.empty() || !init.assignment.empty()) {
      if (init.assignment.size() != segs.size())
        fail(ErrorKind::Usage, "refine: Initial::assignment must have one label per segment");
      for (int l : init.assignment)
        if (l < -1 || l >= int(init.vps.size()))
          fail(ErrorKind::Usage, "refine: Initial::assignment label out of range");
      res.vps = init.vps;
      res.assignment = init.assignment;
    } else {
      VpOptions vo = opt.vp;
      vo.threshold = opt.vp_threshold;
      VpResult d = detect_vps(segs, vo);
      res.vps = std::move(d.vps);
      res.assignment = std::move(d.assignment);
    }
  }
  const int rounds = opt.use_vps ? opt.outer_iterations : 1;
  const int max_it = opt.max_solver_iterations > 0 ? opt.max_solver_iterations : (opt.use_vps ? 20 : 100);
  const ceres::Solver::Options so = solver_options(max_it);
  std::vector<long> iters(segs.size(), 0);
  for (int round = 0; round < rounds; ++round) {
    Segments next(segs.size());
    parallel_dynamic(int(segs.size()), resolve_threads(opt.num_threads), 1, [&](int i) {
      const int l = res.assignment[i];
      const Vp* vp = opt.use_vps && l >= 0 ? &res.vps[std::size_t(l)] : nullptr;
      long it = 0;
      // theta restarts from the initial orientation every round (facts 7.3).
      next[i] = solve_line(fields, res.lines[i], ori[i], vp, opt, so, &it);
      iters[i] += it;
    });
    res.lines = std::move(next);
    res.solves += long(segs.size());
    if (!opt.use_vps) continue;
    res.assignment = assign_vps(res.lines, res.vps, opt.vp_threshold);
    parallel_dynamic(int(res.vps.size()), resolve_threads(opt.num_threads), 1, [&](std::size_t k) {
      refit_vp(res.vps[k], int(k), res.lines, res.assignment, opt, so);
    });
    res.assignment = assign_vps(res.lines, res.vps, opt.vp_threshold);
  }
  for (long it : iters) res.iterations += it;
  for (Vp& v : res.vps) v = canonical(v);
  return res;
}

}  // namespace dlsd::refine
