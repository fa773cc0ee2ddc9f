#pragma once
// The classic fourth-order Runge–Kutta method over one sample of equal substeps, with the
// sensitivities of the result carried exactly through every stage (forward-mode chain rule):
// the one integrator behind robot::DiscreteModel (∂F/∂x, ∂F/∂u) and
// calibration::CalibrationDynamics (∂F/∂x, ∂F/∂λ).
//
// Per substep of length h, from y:
//   k_1 = f(y),  k_2 = f(y + h/2 k_1),  k_3 = f(y + h/2 k_2),  k_4 = f(y + h k_3),
//   y ← y + h/6 (k_1 + 2 k_2 + 2 k_3 + k_4).
// A sensitivity S = ∂y/∂p follows the same recursion with ∂k_i/∂p in place of k_i; what ∂k_i/∂p
// is (the derivative's Jacobian times the stage argument's sensitivity, plus f's own partial in
// p) is the caller's: it knows f's structure (which rows are trivial, what p enters through).
//
// Why one template and not a function per model: both users must produce the same F to the
// last bit (the calibration fits the controllers' model), and the stage loop is where they
// could drift apart. The callback keeps each user's own Jacobian products, so no user's
// floating-point operation order changed when the loops were merged.

#include <cstddef>
#include <tuple>
#include <utility>

namespace doggy::robot::rk4 {

/// c_i: where stage i evaluates f, as a fraction of the substep.
inline constexpr double kStageOffset[4] = {0.0, 0.5, 0.5, 1.0};
/// 6 b_i: the stages' weights in the update (divided by 6 there).
inline constexpr double kStageWeight[4] = {1.0, 2.0, 2.0, 1.0};

namespace detail {

/// One sensitivity's share of the stage data.
template <typename Matrix>
struct SensitivityStages {
  Matrix argument;             ///< ∂(stage argument)/∂p
  Matrix stage_derivative[4];  ///< ∂k_i/∂p
  Matrix increment;            ///< Σ_i 6 b_i ∂k_i/∂p
};

template <typename State, typename StageDerivative, std::size_t... I, typename... Sensitivity>
State step(const State& x, double substep_s, int substeps, const StageDerivative& stage_derivative,
           std::index_sequence<I...>, Sensitivity&... sensitivity) {
  const double h = substep_s;
  std::tuple<SensitivityStages<Sensitivity>...> stages;
  State y = x;
  State k[4];
  for (int s = 0; s < substeps; ++s) {
    State increment = State::Zero();
    (std::get<I>(stages).increment.setZero(), ...);
    for (int i = 0; i < 4; ++i) {
      State argument = y;
      ((std::get<I>(stages).argument = sensitivity), ...);
      if (i > 0) {
        const double c = kStageOffset[i] * h;
        argument += c * k[i - 1];
        ((std::get<I>(stages).argument += c * std::get<I>(stages).stage_derivative[i - 1]), ...);
      }
      stage_derivative(std::as_const(argument), std::as_const(std::get<I>(stages).argument)..., k[i],
                       std::get<I>(stages).stage_derivative[i]...);
      increment += kStageWeight[i] * k[i];
      ((std::get<I>(stages).increment += kStageWeight[i] * std::get<I>(stages).stage_derivative[i]), ...);
    }
    y += (h / 6.0) * increment;
    ((sensitivity += (h / 6.0) * std::get<I>(stages).increment), ...);
  }
  return y;
}

}  // namespace detail

/// `substeps` RK4 steps of length `substep_s` from x; returns the end state.
///
/// Each `sensitivity` (a matrix with the state's rows, any number of columns) enters as ∂x/∂p
/// (the seed: the identity for p = x, zero for a parameter x does not depend on) and leaves as
/// ∂y/∂p of the end state.
///
/// `stage_derivative(argument, argument_sensitivity..., k, k_sensitivity...)` writes k = f(argument)
/// and, for each sensitivity, the total derivative ∂k/∂p = ∂f/∂x · argument_sensitivity + ∂f/∂p.
/// Without sensitivities it is `stage_derivative(argument, k)`.
template <typename State, typename StageDerivative, typename... Sensitivity>
State step(const State& x, double substep_s, int substeps, const StageDerivative& stage_derivative,
           Sensitivity&... sensitivity) {
  return detail::step(x, substep_s, substeps, stage_derivative, std::index_sequence_for<Sensitivity...>{},
                      sensitivity...);
}

}  // namespace doggy::robot::rk4
