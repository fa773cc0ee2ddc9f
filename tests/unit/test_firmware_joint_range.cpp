// The firmware's joint-range guard in the loop (issue 15 §1, docs/firmware.md "Joint-range
// guard"): the firmware core, fed by the plant's sensors over the link as in software in the
// loop (`doggy bat --firmware sil`), plays deliberately diverging policies — a huge constant
// feed-forward torque pushing a joint outward, positive feedback on a joint's angle and rate —
// on each joint in both directions, and on all three joints at once in every sign combination.
// The plant has no end stops: the true joint angles must never leave the range anyway.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "doggy/fw/link_messages.hpp"
#include "doggy/robot/plant.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "firmware_session.hpp"
#include "support/test_parameters.hpp"

namespace {

namespace fw = doggy::fw;
using doggy::test::shippedParameters;

/// Outward: +1 towards the upper limit, −1 towards the lower, 0 not pushed.
using Directions = Eigen::Vector3d;

enum class Divergence {
  kFeedForward,        ///< u_ff = ±1000 N m: the current limit makes it full torque outward
  kPositiveFeedback,   ///< u = +K (x − x_ref) on the joint's own angle and rate: runs away
};

/// A policy step that drives the joints of `directions` outward.
fw::GainStep divergingStep(const Directions& directions, Divergence divergence) {
  fw::GainStep step{};
  for (int i = 0; i < fw::kJoints; ++i) {
    if (directions(i) == 0.0) continue;
    const auto outward = static_cast<float>(directions(i));
    if (divergence == Divergence::kFeedForward) {
      step.u_ff_Nm[i] = 1000.0F * outward;
    } else {
      step.gain[i][i] = 400.0F;              // N m/rad on q_i
      step.gain[i][fw::kJoints + i] = 40.0F;  // N m s/rad on q̇_i
      step.x_ref[i] = -0.05F * outward;       // from rest, the push starts outward
    }
  }
  return step;
}

struct GuardedRun {
  /// Per joint, the least distance of the true plant angle to the nearer limit (negative: outside).
  Eigen::Vector3d min_margin_rad = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  fw::StateMessage last_state;
  int samples_braking = 0;
};

// `seconds` of the diverging policy in the loop: GAINS for the next 2·N_up samples every N_up
// samples (as the PC streams them), the link at 2 Mbaud, the plant with the flexible bearing and
// gyro noise.
GuardedRun runDiverging(const Directions& directions, Divergence divergence, double seconds = 3.0) {
  const auto& p = shippedParameters();
  doggy::experiments::InProcessFirmware core(0xC0DEU);
  doggy::experiments::FirmwareSession session(core, 0x5E55U);
  session.configure(doggy::solvers::firmwareConfig(p));
  fw::GainsMessage gains;
  gains.count = fw::kMaxGainStepsPerFrame;
  for (fw::GainStep& step : gains.steps) step = divergingStep(directions, divergence);
  session.sendGains(gains);
  session.setMode(fw::Mode::kSchedule);
  session.setBytesPerSample(800);

  doggy::robot::PlantOptions options;
  options.seed = 3;
  doggy::robot::Plant plant(p, options);
  EXPECT_EQ(plant.reset(doggy::robot::PlantState::Zero()), doggy::robot::PlantStatus::kOk);
  GuardedRun run;
  std::uint32_t activations_before = 0;
  const int samples = static_cast<int>(std::lround(seconds / p.sample_time_s));
  for (int k = 0; k < samples; ++k) {
    const auto x = doggy::robot::toRigidState(plant.last().state);
    for (int i = 0; i < 3; ++i) {
      run.min_margin_rad(i) = std::min({run.min_margin_rad(i), x(i) - p.joints.lower_limit_rad(i),
                                        p.joints.upper_limit_rad(i) - x(i)});
    }
    const auto exchanged = session.exchange(static_cast<std::uint32_t>(k), plant.last().sensors);
    run.last_state = exchanged.state;
    if (exchanged.state.counters.joint_range_activations != activations_before) ++run.samples_braking;
    activations_before = exchanged.state.counters.joint_range_activations;
    if (k % fw::kSamplesPerUpdate == 0) {
      gains.first_sample = static_cast<std::uint32_t>(k + 1);
      session.sendGains(gains);
    }
    const Eigen::Vector3d pwm(exchanged.actuation.pwm[0], exchanged.actuation.pwm[1], exchanged.actuation.pwm[2]);
    if (plant.step(pwm) != doggy::robot::PlantStatus::kOk) {
      ADD_FAILURE() << "plant: " << plant.message();
      break;
    }
  }
  return run;
}

void expectGuarded(const GuardedRun& run, const char* what) {
  EXPECT_GT(run.min_margin_rad.minCoeff(), 0.0) << what << ": a joint left its range";
  EXPECT_GT(run.last_state.counters.joint_range_activations, 0U) << what;
  EXPECT_EQ(run.last_state.mode, fw::Mode::kFallback) << what << ": the stop holds";
  EXPECT_EQ(run.last_state.fallback_reason, fw::FallbackReason::kJointRange) << what;
}

TEST(FirmwareJointRangeInTheLoop, NoJointLeavesItsRangeUnderADivergingPolicy) {
  double worst_margin_rad = std::numeric_limits<double>::infinity();
  for (const Divergence divergence : {Divergence::kFeedForward, Divergence::kPositiveFeedback}) {
    for (int joint = 0; joint < 3; ++joint) {
      for (const double outward : {1.0, -1.0}) {
        Directions directions = Directions::Zero();
        directions(joint) = outward;
        const GuardedRun run = runDiverging(directions, divergence);
        std::printf("%s, joint %d %+g: its least margin %.4f rad, %d samples braking\n",
                    divergence == Divergence::kFeedForward ? "feed-forward" : "positive feedback", joint + 1, outward,
                    run.min_margin_rad(joint), run.samples_braking);
        expectGuarded(run, "one joint");
        worst_margin_rad = std::min(worst_margin_rad, run.min_margin_rad.minCoeff());
      }
    }
  }
  std::printf("worst margin to a limit: %.4f rad\n", worst_margin_rad);
}

// All three joints pushed at once: the coupling of M(q) makes one joint's push another's load.
TEST(FirmwareJointRangeInTheLoop, NoJointLeavesItsRangeWhenAllThreeArePushed) {
  double worst_margin_rad = std::numeric_limits<double>::infinity();
  for (int signs = 0; signs < 8; ++signs) {
    const Directions directions((signs & 1) ? -1.0 : 1.0, (signs & 2) ? -1.0 : 1.0, (signs & 4) ? -1.0 : 1.0);
    const GuardedRun run = runDiverging(directions, Divergence::kFeedForward);
    std::printf("all joints (%+g, %+g, %+g): least margins %.4f, %.4f, %.4f rad, %d samples braking\n", directions(0),
                directions(1), directions(2), run.min_margin_rad(0), run.min_margin_rad(1), run.min_margin_rad(2),
                run.samples_braking);
    expectGuarded(run, "three joints");
    worst_margin_rad = std::min(worst_margin_rad, run.min_margin_rad.minCoeff());
  }
  std::printf("worst margin to a limit: %.4f rad\n", worst_margin_rad);
}

}  // namespace
