// The controllers' discrete-time model F (RK4 with substeps, zero-order-hold torque): Jacobians
// against finite differences of F itself, the integrator's truncation error against a fine
// integration of the same ODE, and the one-step prediction error against the CVODE plant.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <utility>

#include "doggy/robot/discrete_model.hpp"
#include "doggy/robot/plant.hpp"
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
  // the figures the README reports for the model the controllers see.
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
