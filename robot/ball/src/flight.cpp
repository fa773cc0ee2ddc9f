// The ball's flight with quadratic drag and its Jacobian (flight.hpp).

#include "doggy/ball/flight.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace doggy::ball {
namespace {

using State6 = Eigen::Matrix<double, 6, 1>;
using Sensitivity = Eigen::Matrix<double, 6, 7>;  // ∂x/∂(x_0, c_d)

// The search for a crossing samples the flight this often: far shorter than any rise or fall
// through a height, so a crossing cannot hide between two samples.
constexpr double kCrossingSample_s = 0.01;
constexpr int kBisections = 45;

State6 pack(const BallState& state) {
  State6 x;
  x << state.position_m, state.velocity_m_per_s;
  return x;
}

BallState unpack(const State6& x) { return BallState{x.head<3>(), x.tail<3>()}; }

State6 derivative(const BallProperties& ball, const State6& x) {
  State6 dx;
  dx << x.tail<3>(), acceleration(ball, x.tail<3>());
  return dx;
}

/// ∂f/∂(x, c_d) at x: [0 I 0; 0 −k c_d (|v| I + v vᵀ/|v|) −k |v| v].
Sensitivity derivativeJacobian(const BallProperties& ball, const State6& x) {
  Sensitivity jacobian = Sensitivity::Zero();
  jacobian.block<3, 3>(0, 3).setIdentity();
  const Eigen::Vector3d v = x.tail<3>();
  const double speed = v.norm();
  if (speed > 0.0) {
    const double k = ball.dragFactor_per_m();
    jacobian.block<3, 3>(3, 3) =
        -k * ball.drag_coefficient * (speed * Eigen::Matrix3d::Identity() + v * v.transpose() / speed);
    jacobian.block<3, 1>(3, 6) = -k * speed * v;
  }
  return jacobian;
}

/// The stage derivative of the sensitivity: ∂f/∂x S + ∂f/∂c_d (c_d's own column of S is 0).
Sensitivity sensitivityRate(const BallProperties& ball, const State6& x, const Sensitivity& s) {
  const Sensitivity df = derivativeJacobian(ball, x);
  Sensitivity rate = df.leftCols<6>() * s;
  rate.col(6) += df.col(6);
  return rate;
}

/// One RK4 step of the state and, if given, of its sensitivity through the same stages.
void rk4Step(const BallProperties& ball, double h, State6& x, Sensitivity* s) {
  constexpr double kOffset[4] = {0.0, 0.5, 0.5, 1.0};
  constexpr double kWeight[4] = {1.0, 2.0, 2.0, 1.0};
  State6 increment = State6::Zero(), k = State6::Zero();
  Sensitivity s_increment = Sensitivity::Zero(), s_k = Sensitivity::Zero();
  for (int i = 0; i < 4; ++i) {
    const State6 argument = x + kOffset[i] * h * k;
    if (s != nullptr) {
      const Sensitivity s_argument = *s + kOffset[i] * h * s_k;
      s_k = sensitivityRate(ball, argument, s_argument);
      s_increment += kWeight[i] * s_k;
    }
    k = derivative(ball, argument);
    increment += kWeight[i] * k;
  }
  x += h / 6.0 * increment;
  if (s != nullptr) *s += h / 6.0 * s_increment;
}

void checkTimes(double duration_s, double step_s) {
  if (!(duration_s >= 0.0) || !std::isfinite(duration_s)) {
    throw std::invalid_argument(fmt::format("fly: the duration must be finite and >= 0, got {}", duration_s));
  }
  if (!(step_s > 0.0) || !std::isfinite(step_s)) {
    throw std::invalid_argument(fmt::format("fly: the step must be positive and finite, got {}", step_s));
  }
}

State6 integrate(const BallState& state, double duration_s, const BallProperties& ball, double step_s,
                 Sensitivity* s) {
  checkTimes(duration_s, step_s);
  const int steps = static_cast<int>(std::ceil(duration_s / step_s - 1e-9));
  State6 x = pack(state);
  if (steps <= 0) return x;
  const double h = duration_s / steps;
  for (int i = 0; i < steps; ++i) rk4Step(ball, h, x, s);
  return x;
}

/// The time of the crossing inside [0, span] of the flight starting at `start`, which is above
/// the height at 0 and at or below it at span: bisection, robust to the drag's shape.
double bisectCrossing(const BallState& start, double span, double height_m, const BallProperties& ball) {
  double above = 0.0, below = span;
  for (int i = 0; i < kBisections; ++i) {
    const double middle = 0.5 * (above + below);
    (fly(start, middle, ball).position_m.z() > height_m ? above : below) = middle;
  }
  return 0.5 * (above + below);
}

}  // namespace

Eigen::Vector3d acceleration(const BallProperties& ball, const Eigen::Vector3d& velocity_m_per_s) {
  return ball.gravity() - ball.dragFactor_per_m() * ball.drag_coefficient * velocity_m_per_s.norm() * velocity_m_per_s;
}

BallState fly(const BallState& state, double duration_s, const BallProperties& ball, double step_s) {
  return unpack(integrate(state, duration_s, ball, step_s, nullptr));
}

BallState fly(const BallState& state, double duration_s, const BallProperties& ball, FlightJacobian& jacobian,
              double step_s) {
  Sensitivity s = Sensitivity::Zero();
  s.leftCols<6>().setIdentity();
  const State6 x = integrate(state, duration_s, ball, step_s, &s);
  jacobian.wrt_state = s.leftCols<6>();
  jacobian.wrt_drag_coefficient = s.col(6);
  return unpack(x);
}

double mechanicalEnergy_J(const BallProperties& ball, const BallState& state) {
  return ball.mass_kg * (0.5 * state.velocity_m_per_s.squaredNorm() + ball.gravity_m_per_s2 * state.position_m.z());
}

std::optional<DescendingCrossing> descendingCrossing(const BallState& state, double height_m,
                                                     const BallProperties& ball, double max_time_s) {
  BallState sample = state;
  for (double t = 0.0; t < max_time_s; t += kCrossingSample_s) {
    const double span = std::min(kCrossingSample_s, max_time_s - t);
    const BallState next = fly(sample, span, ball);
    if (sample.position_m.z() > height_m && next.position_m.z() <= height_m) {
      const double time_s = t + bisectCrossing(sample, span, height_m, ball);
      DescendingCrossing crossing;
      FlightJacobian jacobian;
      crossing.time_s = time_s;
      crossing.state = fly(state, time_s, ball, jacobian);
      // x(t*) with t* moving: dt*/dv0 = −(∂z/∂v0) / ż, so dx/dv0 = ∂x/∂v0 + ẋ dt*/dv0.
      const Eigen::Vector3d v = crossing.state.velocity_m_per_s;
      const Eigen::Matrix3d dp_dv0 = jacobian.wrt_state.block<3, 3>(0, 3);
      crossing.landing_wrt_velocity = dp_dv0.topRows<2>() - v.head<2>() * dp_dv0.row(2) / v.z();
      return crossing;
    }
    sample = next;
  }
  return std::nullopt;
}

}  // namespace doggy::ball
