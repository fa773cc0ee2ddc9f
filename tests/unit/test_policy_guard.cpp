// The policy guard of solvers/policy_guard.hpp (docs/safety.md): each refusal reason on a
// prediction built to cross exactly one bound (and accepted just inside it), the two windows, and
// the hold-pose fallback — its reference inside the range and, in closed loop on the rigid model
// with the torque limit, a fast joint braked and held without leaving its range.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/discrete_model.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "doggy/solvers/policy_guard.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::problems::HardConstraints;
using doggy::problems::Input;
using doggy::problems::State;
using doggy::solvers::assessPolicy;
using doggy::solvers::PolicyAssessment;
using doggy::solvers::PolicyGuardSettings;
using doggy::solvers::PolicyRefusal;
using doggy::solvers::SolveResult;
using doggy::solvers::SolveStatus;

constexpr int kSteps = 100;
constexpr double kTorqueLimit_Nm = 25.0;

HardConstraints limits() {
  HardConstraints l;
  l.joint_lower_rad = Eigen::Vector3d(-2.0, -1.0, -0.5);
  l.joint_upper_rad = Eigen::Vector3d(2.0, 1.0, 0.5);
  l.torque_limit_Nm = kTorqueLimit_Nm;
  return l;
}

/// A well-behaved result: the prediction at rest at the zero pose, small feed-forward.
SolveResult quietResult() {
  SolveResult r;
  r.status = SolveStatus::kMaxIterations;
  r.cost = 12.0;
  r.states.assign(kSteps + 1, State::Zero());
  r.policy.sample_time_s = 0.004;
  r.policy.resize(kSteps);
  for (int n = 0; n < kSteps; ++n) {
    const auto j = static_cast<std::size_t>(n);
    r.policy.u_ff[j] = Input::Constant(1.0);
    r.policy.gain[j].setZero();
    r.policy.x_ref[j].setZero();
  }
  return r;
}

TEST(PolicyGuard, AcceptsAQuietPolicy) {
  const PolicyAssessment a = assessPolicy(limits(), quietResult(), 25);
  EXPECT_TRUE(a.accepted()) << a.detail;
  EXPECT_EQ(a.refusal, PolicyRefusal::kNone);
  EXPECT_STREQ(doggy::solvers::toString(a.refusal), "accepted");
  EXPECT_DOUBLE_EQ(a.played_feed_forward_Nm, 1.0);
  EXPECT_DOUBLE_EQ(a.horizon_joint_excess_rad, 0.0);
}

// Each bound, crossed by 1 % and kept with 1 % to spare, at a step inside its window.
TEST(PolicyGuard, EachBoundRefusesJustPastItAndAcceptsJustInside) {
  const PolicyGuardSettings g;
  const double upper_roll = limits().joint_upper_rad(2);
  struct Case {
    int step;           // where the excursion is put
    bool joint;         // a joint excursion (else a feed-forward one)
    double bound;       // the window's margin (rad) or torque (N m)
    PolicyRefusal refusal;
  };
  const Case cases[] = {
      {10, true, g.played_joint_margin_rad, PolicyRefusal::kPlayedJointRange},
      {10, false, g.played_torque_limit_factor * kTorqueLimit_Nm, PolicyRefusal::kPlayedFeedForward},
      {60, true, g.horizon_joint_margin_rad, PolicyRefusal::kHorizonJointRange},
      {60, false, g.horizon_torque_limit_factor * kTorqueLimit_Nm, PolicyRefusal::kHorizonFeedForward},
  };
  for (const Case& c : cases) {
    for (const double scale : {1.01, 0.99}) {
      SolveResult r = quietResult();
      const auto j = static_cast<std::size_t>(c.step);
      if (c.joint) {
        r.states[j](2) = upper_roll + scale * c.bound;
      } else {
        r.policy.u_ff[j](1) = -scale * c.bound;
      }
      const PolicyAssessment a = assessPolicy(limits(), r, g.played_steps, g);
      if (scale > 1.0) {
        EXPECT_EQ(a.refusal, c.refusal) << doggy::solvers::toString(c.refusal) << ": " << a.detail;
        EXPECT_FALSE(a.detail.empty());
      } else {
        EXPECT_TRUE(a.accepted()) << doggy::solvers::toString(c.refusal) << ": " << a.detail;
      }
    }
  }
}

// Open loop and export play the whole policy: a late excursion that the MPC window would only
// measure against the loose horizon bounds is held to the tight ones.
TEST(PolicyGuard, AWholePolicyPlayedIsHeldToTheTightBoundsEverywhere) {
  SolveResult r = quietResult();
  r.policy.u_ff[80](0) = 20.0 * kTorqueLimit_Nm;  // between the played (10) and horizon (40) bounds
  EXPECT_TRUE(assessPolicy(limits(), r, 25).accepted());
  const PolicyAssessment whole = assessPolicy(limits(), r, 0);
  EXPECT_EQ(whole.refusal, PolicyRefusal::kPlayedFeedForward) << whole.detail;
  EXPECT_DOUBLE_EQ(whole.played_feed_forward_Nm, 20.0 * kTorqueLimit_Nm);
}

TEST(PolicyGuard, NonFiniteCostAndMalformedPredictionsAreRefused) {
  SolveResult r = quietResult();
  r.cost = std::numeric_limits<double>::infinity();
  EXPECT_EQ(assessPolicy(limits(), r, 25).refusal, PolicyRefusal::kCost);
  r.cost = 2e15;
  EXPECT_EQ(assessPolicy(limits(), r, 25).refusal, PolicyRefusal::kCost);

  r = quietResult();
  r.policy.gain[3](0, 0) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(assessPolicy(limits(), r, 25).refusal, PolicyRefusal::kNonFinite);

  r = quietResult();
  r.states[40](0) = std::numeric_limits<double>::quiet_NaN();  // a prediction that blew up
  const PolicyAssessment nan_state = assessPolicy(limits(), r, 25);
  EXPECT_EQ(nan_state.refusal, PolicyRefusal::kHorizonJointRange) << nan_state.detail;
  EXPECT_TRUE(std::isinf(nan_state.horizon_joint_excess_rad));

  r = quietResult();
  r.states.pop_back();
  EXPECT_EQ(assessPolicy(limits(), r, 25).refusal, PolicyRefusal::kMalformed);
  r.states.clear();
  r.policy.resize(0);
  EXPECT_EQ(assessPolicy(limits(), r, 25).refusal, PolicyRefusal::kMalformed);
}

TEST(PolicyGuard, TheHeldPoseIsTheCurrentOneInsideTheRange) {
  const PolicyGuardSettings g;
  const doggy::solvers::Gain k_fb = doggy::solvers::fallbackLqrGain(doggy::test::shippedParameters());
  State x_now = State::Zero();
  x_now.head<3>() << 0.3, 1.4, -std::numeric_limits<double>::infinity();  // pitch past its limit
  x_now.segment<3>(3) << 2.0, 0.0, 0.0;
  const doggy::solvers::AffinePolicy hold = doggy::solvers::holdPosePolicy(k_fb, x_now, limits(), g, 10, 0.004);
  ASSERT_EQ(hold.steps(), 10);
  ASSERT_TRUE(hold.allFinite());
  const State& x_hold = hold.x_ref.front();
  EXPECT_DOUBLE_EQ(x_hold(0), 0.3);
  EXPECT_DOUBLE_EQ(x_hold(1), 1.0 - g.hold_margin_rad);
  EXPECT_DOUBLE_EQ(x_hold(2), 0.0);  // a non-finite reading holds the middle of the range
  EXPECT_DOUBLE_EQ(x_hold(6), x_hold(0));  // the motor at its link: no belt torque
  EXPECT_TRUE(x_hold.segment<3>(3).isZero());
  EXPECT_TRUE(hold.evaluate(5, x_hold).isZero());  // at the held pose: no torque
  EXPECT_TRUE(hold.gain[5].isApprox(-k_fb));
}

// The hold brakes a yaw joint turning at 3 rad/s towards its limit and holds it, on the rigid
// model with the commands clipped to τ_lim: it stays inside the range and settles at rest.
TEST(PolicyGuard, TheHoldBrakesAFastJointAndHoldsItInsideTheRange) {
  const auto& parameters = doggy::test::shippedParameters();
  const doggy::robot::DiscreteModel<3> model(doggy::robot::RigidModel(parameters), parameters.sample_time_s);
  const double tau_lim = parameters.torqueLimit_Nm();
  const HardConstraints range = [&] {
    HardConstraints l;
    l.joint_lower_rad = parameters.joints.lower_limit_rad;
    l.joint_upper_rad = parameters.joints.upper_limit_rad;
    l.torque_limit_Nm = tau_lim;
    return l;
  }();
  State x = State::Zero();
  x(0) = range.joint_upper_rad(0) - 0.6;
  x(3) = 3.0;
  x(6) = x(0);
  x(9) = 3.0;
  const doggy::solvers::AffinePolicy hold = doggy::solvers::holdPosePolicy(
      doggy::solvers::fallbackLqrGain(parameters), x, range, PolicyGuardSettings{}, 1, parameters.sample_time_s);
  double highest_rad = x(0);
  for (int n = 0; n < 1000; ++n) {  // 4 s
    const Input u = hold.evaluate(0, x).cwiseMax(-tau_lim).cwiseMin(tau_lim);
    x = model.step(x, u);
    highest_rad = std::max(highest_rad, x(0));
  }
  EXPECT_LT(highest_rad, range.joint_upper_rad(0));
  EXPECT_NEAR(x(0), hold.x_ref.front()(0), 0.02);  // Coulomb friction may stop it short
  EXPECT_LT(x.segment<3>(3).cwiseAbs().maxCoeff(), 1e-2);
}

}  // namespace
