// The controllers' discrete-time model F (RK4 with substeps, zero-order-hold torque): the RK4
// integrator with sensitivities on its own (rk4.hpp: a linear system's closed form, finite
// differences on a nonlinear one), F's Jacobians against finite differences of F itself, the
// integrator's truncation error against a fine integration of the same ODE, and the one-step
// prediction error against the CVODE plant.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <utility>

#include "doggy/robot/discrete_model.hpp"
#include "doggy/robot/plant.hpp"
#include "doggy/robot/rk4.hpp"
#include "support/finite_difference.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::robot::BearingDiscreteModel;
using doggy::robot::BearingModel;
using doggy::robot::RigidDiscreteModel;
using doggy::robot::RigidModel;
using doggy::test::centralJacobian;
using doggy::test::relativeError;
using doggy::test::shippedParameters;

// --- the integrator on its own ------------------------------------------------------------------

TEST(Rk4, LinearSystemIsTheFourthOrderTaylorPolynomialOfTheExponential) {
  // ẋ = A x + B u with u held: one RK4 substep of length h is x ↦ Φ x + Γ u with
  // Φ = Σ_{m≤4} (hA)^m / m! and Γ = h Σ_{m≤3} (hA)^m / (m+1)! B, so n substeps give
  // Φⁿ x + Σ_{k<n} Φ^k Γ u, and the sensitivities are those matrices exactly.
  using State = Eigen::Matrix<double, 4, 1>;
  using StateMatrix = Eigen::Matrix<double, 4, 4>;
  using InputMatrix = Eigen::Matrix<double, 4, 2>;
  StateMatrix a;
  a << 0.0, 1.0, 0.0, 0.0,  //
      -40.0, -3.0, 12.0, 0.5,  //
      0.0, 0.0, 0.0, 1.0,  //
      8.0, 0.2, -25.0, -6.0;
  InputMatrix b;
  b << 0.0, 0.0, 2.0, -1.0, 0.0, 0.0, 0.5, 3.0;
  const State x0(0.3, -1.2, 0.7, 0.4);
  const Eigen::Vector2d u(1.5, -0.8);
  const double h = 0.004 / 3.0;
  const int substeps = 3;

  const StateMatrix ha = h * a, identity = StateMatrix::Identity();
  const StateMatrix phi = identity + ha + ha * ha / 2.0 + ha * ha * ha / 6.0 + ha * ha * ha * ha / 24.0;
  const InputMatrix gamma = h * (identity + ha / 2.0 + ha * ha / 6.0 + ha * ha * ha / 24.0) * b;
  StateMatrix phi_n = identity;
  InputMatrix gamma_n = InputMatrix::Zero();
  for (int s = 0; s < substeps; ++s) {
    gamma_n = phi * gamma_n + gamma;
    phi_n = phi * phi_n;
  }

  StateMatrix dx = StateMatrix::Identity();
  InputMatrix du = InputMatrix::Zero();
  const auto stage_derivative = [&](const State& x, const StateMatrix& x_dx, const InputMatrix& x_du, State& k,
                                    StateMatrix& k_dx, InputMatrix& k_du) {
    k = a * x + b * u;
    k_dx = a * x_dx;
    k_du = a * x_du + b;
  };
  const State y = doggy::robot::rk4::step(x0, h, substeps, stage_derivative, dx, du);
  EXPECT_LT(relativeError(y, phi_n * x0 + gamma_n * u), 1e-14);
  EXPECT_LT(relativeError(dx, phi_n), 1e-14);
  EXPECT_LT(relativeError(du, gamma_n), 1e-14);
  // Without sensitivities the same stages, the same end state to the last bit.
  const State plain = doggy::robot::rk4::step(x0, h, substeps, [&](const State& x, State& k) { k = a * x + b * u; });
  EXPECT_EQ(plain, y);
}

TEST(Rk4, SensitivitiesAreTheDerivativesOfTheStep) {
  // A damped pendulum with a parameter p = (stiffness, damping) in f: ∂y/∂x and ∂y/∂p against
  // central differences of the step itself.
  using State = Eigen::Vector2d;
  using Matrix = Eigen::Matrix2d;
  const auto derivative = [](const State& x, const Eigen::Vector2d& p) {
    return State(x(1), -p(0) * std::sin(x(0)) - p(1) * x(1) * std::abs(x(1)));
  };
  const auto integrate = [&](const State& x0, const Eigen::Vector2d& p, Matrix* dx, Matrix* dp) {
    const double h = 0.01;
    const int substeps = 5;
    if (dx == nullptr) {
      return doggy::robot::rk4::step(x0, h, substeps, [&](const State& x, State& k) { k = derivative(x, p); });
    }
    dx->setIdentity();
    dp->setZero();
    const auto stage_derivative = [&](const State& x, const Matrix& x_dx, const Matrix& x_dp, State& k, Matrix& k_dx,
                                      Matrix& k_dp) {
      k = derivative(x, p);
      Matrix fx, fp;
      fx << 0.0, 1.0, -p(0) * std::cos(x(0)), -2.0 * p(1) * std::abs(x(1));
      fp << 0.0, 0.0, -std::sin(x(0)), -x(1) * std::abs(x(1));
      k_dx = fx * x_dx;
      k_dp = fx * x_dp + fp;
    };
    return doggy::robot::rk4::step(x0, h, substeps, stage_derivative, *dx, *dp);
  };
  const Eigen::Vector2d p(30.0, 0.4);
  for (const State& x0 : {State(0.8, -2.0), State(-2.5, 4.0), State(0.1, 0.3)}) {
    Matrix dx, dp;
    const State y = integrate(x0, p, &dx, &dp);
    EXPECT_EQ(y, integrate(x0, p, nullptr, nullptr));
    const auto fd_x = centralJacobian([&](const State& v) { return integrate(v, p, nullptr, nullptr); }, x0, 1e-6);
    const auto fd_p = centralJacobian([&](const Eigen::Vector2d& v) { return integrate(x0, v, nullptr, nullptr); }, p, 1e-6);
    EXPECT_LT(relativeError(dx, fd_x), 1e-8);
    EXPECT_LT(relativeError(dp, fd_p), 1e-8);
  }
}

// --- F ---------------------------------------------------------------------------------------------

template <typename Discrete>
void expectJacobiansOfF(std::uint64_t seed, doggy::robot::InputHold hold) {
  using Model = typename Discrete::Model;
  const Discrete f(Model(shippedParameters()), shippedParameters().sample_time_s, Discrete::kDefaultSubsteps, hold);
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> d(-1.0, 1.0);
  for (int i = 0; i < 10; ++i) {
    typename Model::State x;
    for (int k = 0; k < x.size(); ++k) x(k) = 0.3 * d(g);
    for (int k = 0; k < Model::kBearingDof; ++k) x(k) *= 0.05;
    const Eigen::Vector3d u(10 * d(g), 10 * d(g), 10 * d(g));
    typename Model::StateMatrix a;
    typename Model::InputMatrix b;
    const auto next = f.stepWithJacobians(x, u, a, b);
    EXPECT_LT(relativeError(next, f.step(x, u)), 1e-14);
    const auto fd_a = centralJacobian([&](const typename Model::State& v) { return f.step(v, u); }, x, 1e-7);
    const auto fd_b = centralJacobian([&](const Eigen::Vector3d& v) { return f.step(x, v); }, u, 1e-5);
    EXPECT_LT(relativeError(a, fd_a), 1e-7);
    EXPECT_LT(relativeError(b, fd_b), 1e-7);
  }
}

TEST(DiscreteModel, JacobiansAreTheDerivativesOfF) {
  for (const auto hold : {doggy::robot::InputHold::kTorque, doggy::robot::InputHold::kPwm}) {
    expectJacobiansOfF<RigidDiscreteModel>(1, hold);
    expectJacobiansOfF<BearingDiscreteModel>(2, hold);
  }
}

TEST(DiscreteModel, LinearisedDiscretisationApproximatesTheJacobiansOfF) {
  // Exact for linear dynamics: with the friction off, at rest with q = θ the coupling torque is
  // zero and only M(q) is nonlinear, so both agree closely; with friction and motion they agree
  // to the size of the nonlinearity over one sample.
  for (const auto hold : {doggy::robot::InputHold::kTorque, doggy::robot::InputHold::kPwm}) {
    auto p = shippedParameters();
    p.joints.coulomb_friction_Nm.setZero();
    const RigidDiscreteModel frictionless(RigidModel(p), 0.004, 4, hold);
    RigidModel::State x = RigidModel::State::Zero();
    x.segment<3>(0) << 0.2, -0.3, 0.1;
    x.segment<3>(6) = x.segment<3>(0);
    RigidModel::StateMatrix a_exact, a_lin;
    RigidModel::InputMatrix b_exact, b_lin;
    frictionless.stepWithJacobians(x, Eigen::Vector3d::Zero(), a_exact, b_exact);
    frictionless.linearisedDiscretisation(x, Eigen::Vector3d::Zero(), a_lin, b_lin);
    EXPECT_LT(relativeError(a_lin, a_exact), 1e-6);
    EXPECT_LT(relativeError(b_lin, b_exact), 1e-6);
    {  // the bearing model's block structure (its motors drive link coordinates 2..4)
      const BearingDiscreteModel bearing(doggy::robot::BearingModel(p), 0.004, 4, hold);
      doggy::robot::BearingModel::State xb = doggy::robot::BearingModel::State::Zero();
      xb.segment<3>(2) << 0.2, -0.3, 0.1;
      xb.segment<3>(10) = xb.segment<3>(2);
      doggy::robot::BearingModel::StateMatrix ab_exact, ab_lin;
      doggy::robot::BearingModel::InputMatrix bb_exact, bb_lin;
      bearing.stepWithJacobians(xb, Eigen::Vector3d::Zero(), ab_exact, bb_exact);
      bearing.linearisedDiscretisation(xb, Eigen::Vector3d::Zero(), ab_lin, bb_lin);
      EXPECT_LT(relativeError(ab_lin, ab_exact), 1e-6);
      EXPECT_LT(relativeError(bb_lin, bb_exact), 1e-6);
    }
    for (const int substeps : {1, 3, 5}) {  // composition by squaring for any substep count
      const RigidDiscreteModel odd(RigidModel(p), 0.004, substeps, hold);
      odd.stepWithJacobians(x, Eigen::Vector3d::Zero(), a_exact, b_exact);
      odd.linearisedDiscretisation(x, Eigen::Vector3d::Zero(), a_lin, b_lin);
      EXPECT_LT(relativeError(a_lin, a_exact), 1e-5) << substeps;
      EXPECT_LT(relativeError(b_lin, b_exact), 1e-5) << substeps;
    }

    const RigidDiscreteModel f(RigidModel(shippedParameters()), 0.004, 4, hold);
    x.segment<3>(3) << 1.0, -0.5, 0.8;
    x.segment<3>(9) << 1.1, -0.6, 0.7;
    const Eigen::Vector3d u(5.0, -3.0, 2.0);
    f.stepWithJacobians(x, u, a_exact, b_exact);
    f.linearisedDiscretisation(x, u, a_lin, b_lin);
    EXPECT_LT(relativeError(a_lin, a_exact), 2e-2);
    EXPECT_LT(relativeError(b_lin, b_exact), 2e-2);
  }
}

TEST(DiscreteModel, RejectsBadConfiguration) {
  EXPECT_THROW(RigidDiscreteModel(RigidModel(shippedParameters()), 0.0), std::invalid_argument);
  EXPECT_THROW(RigidDiscreteModel(RigidModel(shippedParameters()), 0.004, 0), std::invalid_argument);
}

TEST(DiscreteModel, TruncationErrorAgainstAFineIntegration) {
  // Same ODE and held torque, RK4 at 2 × 2 ms (the batting config's default) and 4 × 1 ms
  // against RK4 at 400 × 10 µs, over 1 s of a varying torque and through standstill (where the
  // friction sigmoid is steepest: λ ≈ −1200 1/s, so 2 ms substeps sit at λh = −2.4, inside
  // RK4's stability interval down to −2.79, and one 4 ms step at −4.8 is outside it).
  const RigidModel model(shippedParameters());
  const RigidDiscreteModel fine(model, 0.004, 400);
  for (const auto& [substeps, bound] : {std::pair{2, 5e-3}, std::pair{4, 1e-4}}) {
    const RigidDiscreteModel coarse(model, 0.004, substeps);
    RigidModel::State xc = RigidModel::State::Zero(), xf = xc;
    Eigen::Vector4d worst = Eigen::Vector4d::Zero();  // q, q̇, θ, θ̇
    for (int n = 0; n < 250; ++n) {
      const double t = n * 0.004;
      const Eigen::Vector3d u(8 * std::sin(2 * std::numbers::pi * 1.3 * t), 6 * std::sin(2 * std::numbers::pi * 2.1 * t),
                              4 * std::cos(2 * std::numbers::pi * 0.7 * t));
      xc = coarse.step(xc, u);
      xf = fine.step(xf, u);
      for (int block = 0; block < 4; ++block) {
        worst(block) = std::max(worst(block), (xc - xf).segment<3>(3 * block).cwiseAbs().maxCoeff());
      }
    }
    std::printf("[ figure ] F (RK4, %d substeps) vs fine integration over 1 s: max error q %.3g rad, dq %.3g rad/s, "
                "theta %.3g rad, dtheta %.3g rad/s\n", substeps, worst(0), worst(1), worst(2), worst(3));
    EXPECT_LT(worst.maxCoeff(), bound) << substeps;
  }
}

TEST(DiscreteModel, OneStepErrorAgainstThePlant) {
  // The plant holds the pwm and integrates continuously; F predicts one sample from the plant's
  // state with the torque the pwm produces at the sample instant. With the torque held (thesis)
  // the back EMF acting within the sample is missed; with the pwm held it is modelled. These are
  // the figures docs/model.md reports for the model the controllers see.
  const auto& p = shippedParameters();
  doggy::robot::PlantOptions options;
  options.bearing = false;
  options.effects = {};
  options.sensor_noise = false;
  doggy::robot::Plant plant(p, options);
  ASSERT_EQ(plant.reset(doggy::robot::PlantState::Zero()), doggy::robot::PlantStatus::kOk);
  const RigidDiscreteModel torque_hold(RigidModel(p), p.sample_time_s, 4, doggy::robot::InputHold::kTorque);
  const RigidDiscreteModel pwm_hold(RigidModel(p), p.sample_time_s, 4, doggy::robot::InputHold::kPwm);
  const auto driver = p.driver();
  using Vec12 = Eigen::Matrix<double, 12, 1>;
  Vec12 worst_torque_hold = Vec12::Zero(), worst_pwm_hold = Vec12::Zero();
  for (int n = 0; n < 500; ++n) {
    const double t = n * p.sample_time_s;
    // Small enough to stay inside the current-limit band, so only the hold differs.
    const Eigen::Vector3d pwm(0.1 * std::sin(2 * std::numbers::pi * 1.0 * t), 0.08 * std::sin(2 * std::numbers::pi * 1.7 * t),
                              0.06 * std::sin(2 * std::numbers::pi * 0.8 * t + 1.0));
    const RigidModel::State x = doggy::robot::toRigidState(plant.last().state);
    Eigen::Vector3d u;
    for (int i = 0; i < 3; ++i) u(i) = doggy::fw::torqueFromPwm_Nm(driver, pwm(i), x(RigidModel::kThetad + i));
    const RigidModel::State by_torque_hold = torque_hold.step(x, u), by_pwm_hold = pwm_hold.step(x, u);
    ASSERT_EQ(plant.step(pwm), doggy::robot::PlantStatus::kOk);
    const RigidModel::State actual = doggy::robot::toRigidState(plant.last().state);
    worst_torque_hold = worst_torque_hold.cwiseMax((by_torque_hold - actual).cwiseAbs());
    worst_pwm_hold = worst_pwm_hold.cwiseMax((by_pwm_hold - actual).cwiseAbs());
  }
  for (const auto& [name, worst] : {std::pair{"torque hold (thesis)", worst_torque_hold}, std::pair{"pwm hold", worst_pwm_hold}}) {
    std::printf("[ figure ] one-step error of F, %s, against the plant over 2 s: q %.3g rad, dq %.3g rad/s, "
                "theta %.3g rad, dtheta %.3g rad/s\n",
                name, worst.segment<3>(0).maxCoeff(), worst.segment<3>(3).maxCoeff(), worst.segment<3>(6).maxCoeff(),
                worst.segment<3>(9).maxCoeff());
  }
  // Holding the pwm removes the dominant error (the back EMF within the sample, ≈ 1e-2 rad/s of
  // motor velocity per step); what remains is RK4 truncation error near standstill.
  EXPECT_GT(worst_torque_hold.segment<3>(9).maxCoeff(), 5e-3);
  EXPECT_LT(worst_pwm_hold.segment<3>(9).maxCoeff(), 5e-4);
  EXPECT_LT(worst_pwm_hold.segment<3>(0).maxCoeff(), 1e-7);
  EXPECT_LT(worst_pwm_hold.maxCoeff(), 0.02 * worst_torque_hold.maxCoeff());
}

}  // namespace
