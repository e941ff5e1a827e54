// bench_eval [N...]: match_segments (per connected component) against the full-matrix Hungarian
// on N random segments and their jittered copies; prints times and the speed-up ratio.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "dlsd/eval/assignment.hpp"
#include "dlsd/eval/distances.hpp"
#include "dlsd/eval/line_metrics.hpp"

namespace {

using namespace dlsd;
using namespace dlsd::eval;
using Clock = std::chrono::steady_clock;

void scene(int n, Segments& a, Segments& b) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> X(0, 1280), Y(0, 960), A(0, M_PI), L(8, 60), J(-2, 2);
  for (int k = 0; k < n; ++k) {
    const double cx = X(rng), cy = Y(rng), an = A(rng), l = L(rng);
    const Segment s{cx - l * std::cos(an), cy - l * std::sin(an), cx + l * std::cos(an),
                    cy + l * std::sin(an)};
    a.push_back(s);
    if (k % 5) b.push_back({s.x1 + J(rng), s.y1 + J(rng), s.x2 + J(rng), s.y2 + J(rng)});
  }
}

double full_matching(const Segments& a, const Segments& b) {
  const Matrix d = orthogonal_distance(a, b), ang = angular_distance(a, b), ov = symmetric_overlap(a, b);
  Matrix m = d;
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j)
      if (d(i, j) > 5 || ang(i, j) > M_PI / 6 || ov(i, j) <= 0.5) m(i, j) = 100000;
  int n = 0;
  for (auto [i, j] : linear_sum_assignment(m)) n += m(i, j) < 100000;
  return n;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> sizes{250, 500, 1000, 2000};
  if (argc > 1) {
    sizes.clear();
    for (int i = 1; i < argc; ++i) sizes.push_back(std::stoi(argv[i]));
  }
  std::printf("%8s %14s %14s %8s %8s\n", "lines", "component ms", "full ms", "ratio", "matches");
  for (int n : sizes) {
    Segments a, b;
    scene(n, a, b);
    auto t0 = Clock::now();
    const auto m = match_segments(a, b, LineDistance::Orthogonal);
    const double tc = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    t0 = Clock::now();
    const double nf = full_matching(a, b);
    const double tf = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
    std::printf("%8d %14.1f %14.1f %8.1f %4zu/%-4.0f\n", n, tc, tf, tf / tc, m.size(), nf);
  }
  return 0;
}
