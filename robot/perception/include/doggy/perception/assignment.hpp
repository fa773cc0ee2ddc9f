#pragma once
// The optimal one-to-one assignment of rows to columns (the Hungarian method with potentials,
// O(n³)): the tracker's global nearest-neighbour step, which gives every track at most one
// candidate and every candidate at most one track per frame.

#include <vector>

#include <Eigen/Core>

namespace doggy::perception {

/// Costs of a forbidden pairing; any entry at or above it is never chosen when another
/// complete assignment avoids it.
inline constexpr double kForbiddenCost = 1e12;

/// For a square cost matrix, the column of every row minimising the total cost.
std::vector<int> minimumCostAssignment(const Eigen::MatrixXd& cost);

}  // namespace doggy::perception
