#include "dlsd/eval/assignment.hpp"

#include <algorithm>
#include <limits>

#include "dlsd/error.hpp"

namespace dlsd::eval {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct Lap {
  const Eigen::MatrixXd& c;  // nr <= nc
  int nr, nc;
  std::vector<double> u, v, spc;
  std::vector<int> path, col4row, row4col, remaining;
  std::vector<char> SR, SC;

  explicit Lap(const Eigen::MatrixXd& cost)
      : c(cost),
        nr(int(cost.rows())),
        nc(int(cost.cols())),
        u(std::size_t(nr), 0.0),
        v(std::size_t(nc), 0.0),
        spc(std::size_t(nc)),
        path(std::size_t(nc), -1),
        col4row(std::size_t(nr), -1),
        row4col(std::size_t(nc), -1),
        remaining(std::size_t(nc)),
        SR(std::size_t(nr)),
        SC(std::size_t(nc)) {}

  // Dijkstra-like search from free row `cur` over reduced costs; returns the free sink column.
  int augmenting_path(int cur, double& min_val) {
    min_val = 0;
    int num_remaining = nc;
    for (int it = 0; it < nc; ++it) remaining[std::size_t(it)] = nc - it - 1;
    std::fill(SR.begin(), SR.end(), 0);
    std::fill(SC.begin(), SC.end(), 0);
    std::fill(spc.begin(), spc.end(), kInf);
    int sink = -1, i = cur;
    while (sink == -1) {
      int index = -1;
      double lowest = kInf;
      SR[std::size_t(i)] = 1;
      for (int it = 0; it < num_remaining; ++it) {
        const auto j = std::size_t(remaining[std::size_t(it)]);
        const double r = min_val + c(i, Eigen::Index(j)) - u[std::size_t(i)] - v[j];
        if (r < spc[j]) {
          path[j] = i;
          spc[j] = r;
        }
        if (spc[j] < lowest || (spc[j] == lowest && row4col[j] == -1)) {
          lowest = spc[j];
          index = it;
        }
      }
      min_val = lowest;
      if (min_val == kInf) return -1;
      const int j = remaining[std::size_t(index)];
      if (row4col[std::size_t(j)] == -1)
        sink = j;
      else
        i = row4col[std::size_t(j)];
      SC[std::size_t(j)] = 1;
      remaining[std::size_t(index)] = remaining[std::size_t(--num_remaining)];
    }
    return sink;
  }

  void solve() {
    for (int cur = 0; cur < nr; ++cur) {
      double min_val = 0;
      const int sink = augmenting_path(cur, min_val);
      if (sink < 0) fail(ErrorKind::Internal, "linear_sum_assignment: infeasible cost matrix");
      u[std::size_t(cur)] += min_val;
      for (int i = 0; i < nr; ++i)
        if (SR[std::size_t(i)] && i != cur)
          u[std::size_t(i)] += min_val - spc[std::size_t(col4row[std::size_t(i)])];
      for (int j = 0; j < nc; ++j)
        if (SC[std::size_t(j)]) v[std::size_t(j)] -= min_val - spc[std::size_t(j)];
      for (int j = sink;;) {
        const int i = path[std::size_t(j)];
        row4col[std::size_t(j)] = i;
        std::swap(col4row[std::size_t(i)], j);
        if (i == cur) break;
      }
    }
  }
};

}  // namespace

std::vector<std::pair<int, int>> linear_sum_assignment(const Eigen::MatrixXd& cost) {
  if (!cost.allFinite()) fail(ErrorKind::Usage, "linear_sum_assignment: cost matrix has non-finite entries");
  std::vector<std::pair<int, int>> out;
  if (cost.size() == 0) return out;
  const bool transpose = cost.rows() > cost.cols();
  const Eigen::MatrixXd ct = transpose ? Eigen::MatrixXd(cost.transpose()) : Eigen::MatrixXd();
  Lap lap(transpose ? ct : cost);
  lap.solve();
  for (int i = 0; i < lap.nr; ++i) {
    const int j = lap.col4row[std::size_t(i)];
    out.emplace_back(transpose ? j : i, transpose ? i : j);
  }
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace dlsd::eval
