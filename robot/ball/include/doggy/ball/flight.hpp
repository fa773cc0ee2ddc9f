#pragma once
// The ball's flight with quadratic drag,
//   ṗ = v,   v̇ = g − k c_d |v| v,   k = ρ A / (2 m),
// integrated by classic RK4 with a fixed step (at most `step_s`, shortened so that a whole
// number of steps spans the duration). The flight map Φ_T(x, c_d) and its Jacobian with respect
// to the state and to the drag coefficient come from the same RK4 stages (the derivative of the
// discrete map itself, not of the ODE: exact up to round-off against finite differences of fly).
// The tracker estimates c_d on line with it; the throw generator and the hitting planner shoot
// with it.

#include <optional>

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"

namespace doggy::ball {

/// The ball's state in W.
struct BallState {
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d velocity_m_per_s = Eigen::Vector3d::Zero();
};

/// The default RK4 step: 1 ms keeps a 1 s flight within 1e-9 m of the exact solution
/// (docs/ball.md, "Flight").
inline constexpr double kDefaultFlightStep_s = 1e-3;

/// ∂Φ/∂x (6×6, rows and columns (p, v)) and ∂Φ/∂c_d (6×1).
struct FlightJacobian {
  Eigen::Matrix<double, 6, 6> wrt_state = Eigen::Matrix<double, 6, 6>::Identity();
  Eigen::Matrix<double, 6, 1> wrt_drag_coefficient = Eigen::Matrix<double, 6, 1>::Zero();
};

/// The ball's acceleration at velocity v: g − k c_d |v| v.
Eigen::Vector3d acceleration(const BallProperties& ball, const Eigen::Vector3d& velocity_m_per_s);

/// The state after `duration_s` ≥ 0 of free flight. Throws std::invalid_argument for a negative
/// or non-finite duration or step.
BallState fly(const BallState& state, double duration_s, const BallProperties& ball,
              double step_s = kDefaultFlightStep_s);

/// fly() and, into `jacobian`, the derivative of the result with respect to the initial state
/// and c_d.
BallState fly(const BallState& state, double duration_s, const BallProperties& ball,
              FlightJacobian& jacobian, double step_s = kDefaultFlightStep_s);

/// Mechanical energy per the ball: ½ m |v|² + m |g| z, joules.
double mechanicalEnergy_J(const BallProperties& ball, const BallState& state);

/// Where a ball first crosses the height z = `height_m` moving down, within `max_time_s`.
struct DescendingCrossing {
  double time_s = 0.0;
  BallState state;
  /// ∂(x, y at the crossing)/∂(initial velocity): the landing point's sensitivity, with the
  /// crossing time moving along (implicit function theorem on z(t) = height).
  Eigen::Matrix<double, 2, 3> landing_wrt_velocity = Eigen::Matrix<double, 2, 3>::Zero();
};

/// The first downward crossing of z = height_m after the start, or nothing if the ball does not
/// come down through that height within max_time_s (it stays above, or never rises to it).
std::optional<DescendingCrossing> descendingCrossing(const BallState& state, double height_m,
                                                     const BallProperties& ball, double max_time_s);

}  // namespace doggy::ball
