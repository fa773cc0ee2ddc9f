// The Hungarian method (assignment.hpp): shortest augmenting paths with row and column
// potentials, one row added per round.

#include "doggy/perception/assignment.hpp"

#include <limits>
#include <stdexcept>

namespace doggy::perception {

std::vector<int> minimumCostAssignment(const Eigen::MatrixXd& cost) {
  if (cost.rows() != cost.cols()) throw std::invalid_argument("minimumCostAssignment: the cost matrix must be square");
  const int n = static_cast<int>(cost.rows());
  constexpr double kInfinity = std::numeric_limits<double>::infinity();
  // 1-based with a virtual column 0 holding the row being added (the classic formulation).
  std::vector<double> u(static_cast<std::size_t>(n + 1), 0.0), v(static_cast<std::size_t>(n + 1), 0.0);
  std::vector<int> row_of(static_cast<std::size_t>(n + 1), 0), way(static_cast<std::size_t>(n + 1), 0);
  for (int i = 1; i <= n; ++i) {
    row_of[0] = i;
    int column = 0;
    std::vector<double> reach(static_cast<std::size_t>(n + 1), kInfinity);
    std::vector<bool> used(static_cast<std::size_t>(n + 1), false);
    do {
      used[static_cast<std::size_t>(column)] = true;
      const int row = row_of[static_cast<std::size_t>(column)];
      double delta = kInfinity;
      int next = 0;
      for (int j = 1; j <= n; ++j) {
        const auto sj = static_cast<std::size_t>(j);
        if (used[sj]) continue;
        const double reduced = cost(row - 1, j - 1) - u[static_cast<std::size_t>(row)] - v[sj];
        if (reduced < reach[sj]) {
          reach[sj] = reduced;
          way[sj] = column;
        }
        if (reach[sj] < delta) {
          delta = reach[sj];
          next = j;
        }
      }
      for (int j = 0; j <= n; ++j) {
        const auto sj = static_cast<std::size_t>(j);
        if (used[sj]) {
          u[static_cast<std::size_t>(row_of[sj])] += delta;
          v[sj] -= delta;
        } else {
          reach[sj] -= delta;
        }
      }
      column = next;
    } while (row_of[static_cast<std::size_t>(column)] != 0);
    do {
      const int previous = way[static_cast<std::size_t>(column)];
      row_of[static_cast<std::size_t>(column)] = row_of[static_cast<std::size_t>(previous)];
      column = previous;
    } while (column != 0);
  }
  std::vector<int> column_of(static_cast<std::size_t>(n), -1);
  for (int j = 1; j <= n; ++j) column_of[static_cast<std::size_t>(row_of[static_cast<std::size_t>(j)] - 1)] = j - 1;
  return column_of;
}

}  // namespace doggy::perception
