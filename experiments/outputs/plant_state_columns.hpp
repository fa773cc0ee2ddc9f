#pragma once
// The plant state as the outputs show it: the CSV columns in the bearing layout of eq. (3.19)
// and the gnuplot panels of the joint states (thesis Fig. 4.8 and 5.4), shared by every
// subcommand that writes a trajectory.

#include <numbers>
#include <string>
#include <vector>

#include "doggy/robot/dynamics.hpp"

namespace doggy::experiments {

inline constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;
// Links (q1..q3) and motors (θ1..θ3) in the plant's bearing layout, eq. (3.19).
inline constexpr Eigen::Index kLinkQ = robot::BearingModel::kQ + robot::BearingModel::kBearingDof;
inline constexpr Eigen::Index kLinkQd = robot::BearingModel::kQd + robot::BearingModel::kBearingDof;
inline constexpr Eigen::Index kTheta = robot::BearingModel::kTheta;
inline constexpr Eigen::Index kThetad = robot::BearingModel::kThetad;

/// "time_s" and the 16 plant-state columns in the bearing layout (q_b1_rad … dtheta3_rad_per_s).
std::vector<std::string> timeAndPlantStateColumns();

/// The gnuplot panels of link/motor positions and velocities per joint (thesis Fig. 4.8 and
/// 5.4): expects `joint_name`, `joint_color` and `data_file` with columns 1 time, 2-4 q (deg),
/// 5-7 θ (deg), 8-10 dq (deg/s), 11-13 dθ (deg/s).
const std::string& jointStatePanelsGnuplot();

}  // namespace doggy::experiments
