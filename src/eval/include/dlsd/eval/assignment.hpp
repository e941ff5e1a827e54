// Rectangular linear assignment (minimum total cost, min(rows, cols) pairs), the shortest
// augmenting path algorithm of Crouse (2016) that scipy.optimize.linear_sum_assignment uses.
#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

namespace dlsd::eval {

// Returns (row, col) pairs sorted by row. Costs must be finite (throws dlsd::Error(Usage)).
std::vector<std::pair<int, int>> linear_sum_assignment(const Eigen::MatrixXd& cost);

}  // namespace dlsd::eval
