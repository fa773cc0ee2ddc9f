// The closed-loop batting run of experiments/closed_loop/closed_loop.hpp (thesis §5.5, Pseudo Code 1
// and 2) against the CVODE plant: the policy shift of PC1 line 7, the bookkeeping of a run
// (samples, solves, the hand-over of a delayed policy), and the accuracy figures of the thesis
// task of Table 5.1 (t_d = 0.6 s, p_d = (0, 0, 2.0233) m, v_d = (1.7629, 1.7629, 0) m/s) in the
// nominal plant: MPC, open loop, with a computation delay, and with the Table 5.1 model variant
// that neglects the belt damping.
//
// To stay fast, the runs use the shipped batting config with a 0.8 s horizon and end 0.1 s after
// t_d (the hit is decided by then). The bounds sit above the measured figures (quoted at each
// assertion, Release build) with room for rounding across platforms, and below what a broken
// loop gives (e.g. a controller running one sample late, or the wrong hit step).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <cstdio>
#include <map>
#include <stdexcept>
#include <string>

#include "closed_loop.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/random_tasks.hpp"
#include "doggy/problems/task.hpp"
#include "doggy/robot/parameters.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::experiments::ClosedLoopMode;
using doggy::experiments::ClosedLoopResult;
using doggy::experiments::ClosedLoopSettings;
using doggy::experiments::runClosedLoop;
using doggy::experiments::shiftPolicy;
using doggy::solvers::AffinePolicy;

constexpr double kShortHorizon_s = 0.8;
constexpr double kHitTime_s = 0.6;
constexpr double kRunAfterHit_s = 0.1;

doggy::problems::HitTask thesisTask() {
  doggy::problems::HitTask task;
  task.hit_time_s = kHitTime_s;
  task.position_m = Eigen::Vector3d(0.0, 0.0, 2.0233);
  task.velocity_mps = Eigen::Vector3d(1.7629, 1.7629, 0.0);
  return task;
}

const doggy::problems::BattingConfig& testConfig() {
  static const doggy::problems::BattingConfig config = [] {
    doggy::problems::BattingConfig c =
        doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
    c.horizon_s = kShortHorizon_s;
    return c;
  }();
  return config;
}

ClosedLoopSettings shortSettings() {
  ClosedLoopSettings settings;
  settings.duration_s = kHitTime_s + kRunAfterHit_s;
  return settings;
}

/// Runs are cached by a key, so tests sharing a configuration share its (slow) run.
const ClosedLoopResult& cachedRun(const std::string& key, const ClosedLoopSettings& settings) {
  static std::map<std::string, ClosedLoopResult> runs;
  auto found = runs.find(key);
  if (found == runs.end()) {
    found = runs.emplace(key, runClosedLoop(doggy::test::shippedParameters(), testConfig(), thesisTask(), settings))
                .first;
    const ClosedLoopResult& r = found->second;
    if (r.position_error_m && r.velocity_error_mps) {
      std::printf("[ measured ] %-22s |e_p| = %.3f mm (%.3f, %.3f, %.3f), |e_v| = %.4f m/s (%.4f, %.4f, %.4f), "
                  "solves %zu, median solve %.1f ms\n",
                  key.c_str(), 1e3 * r.position_error_m->norm(), 1e3 * r.position_error_m->x(),
                  1e3 * r.position_error_m->y(), 1e3 * r.position_error_m->z(), r.velocity_error_mps->norm(),
                  r.velocity_error_mps->x(), r.velocity_error_mps->y(), r.velocity_error_mps->z(), r.solves.size(),
                  1e3 * r.solve_time_median_s);
    }
  }
  return found->second;
}

const ClosedLoopResult& nominalMpc() { return cachedRun("mpc nominal", shortSettings()); }

/// A policy whose every entry names its step: u_ff[n] = (n, 0, 0), K[n] = n, x_ref[n] = n.
AffinePolicy numberedPolicy(int steps) {
  AffinePolicy policy;
  policy.sample_time_s = 0.004;
  policy.resize(steps);
  for (int n = 0; n < steps; ++n) {
    const auto i = static_cast<std::size_t>(n);
    policy.u_ff[i] = Eigen::Vector3d(n, 0.0, 0.0);
    policy.gain[i].setConstant(n);
    policy.x_ref[i].setConstant(n);
  }
  return policy;
}

double stepOf(const AffinePolicy& policy, int n) { return policy.u_ff[static_cast<std::size_t>(n)].x(); }

/// A scalar error figure: position error in mm plus velocity error in cm/s.
double combinedError(const ClosedLoopResult& r) {
  return 1e3 * r.position_error_m->norm() + 1e2 * r.velocity_error_mps->norm();
}

// --- the policy shift of PC1 line 7 -----------------------------------------------------------

TEST(ShiftPolicy, DropsTheFirstStepsAndRepeatsTheLastOne) {
  const AffinePolicy policy = numberedPolicy(12);
  const AffinePolicy shifted = shiftPolicy(policy, 5);
  ASSERT_EQ(shifted.steps(), 12);
  EXPECT_EQ(shifted.sample_time_s, policy.sample_time_s);
  for (int n = 0; n < 12; ++n) {
    // {K̄_5 … K̄_11, K̄_11 (1), …, K̄_11 (5)}.
    const int expected = std::min(n + 5, 11);
    const auto i = static_cast<std::size_t>(n);
    EXPECT_EQ(stepOf(shifted, n), expected) << "n = " << n;
    EXPECT_TRUE(shifted.gain[i].isConstant(expected)) << "n = " << n;
    EXPECT_TRUE(shifted.x_ref[i].isConstant(expected)) << "n = " << n;
    // The thesis' homogeneous gain moves with it.
    EXPECT_TRUE(shifted.homogeneous(n).isApprox(policy.homogeneous(expected))) << "n = " << n;
  }
}

TEST(ShiftPolicy, ZeroLongAndEmptyShifts) {
  const AffinePolicy policy = numberedPolicy(6);
  const AffinePolicy same = shiftPolicy(policy, 0);
  for (int n = 0; n < 6; ++n) EXPECT_EQ(stepOf(same, n), n);
  const AffinePolicy past_end = shiftPolicy(policy, 40);
  ASSERT_EQ(past_end.steps(), 6);
  for (int n = 0; n < 6; ++n) EXPECT_EQ(stepOf(past_end, n), 5);
  EXPECT_EQ(shiftPolicy(AffinePolicy{}, 5).steps(), 0);
  EXPECT_THROW((void)shiftPolicy(policy, -1), std::invalid_argument);
}

TEST(ClosedLoopSetup, ZeroPolicyAndModelVariant) {
  const AffinePolicy zero = doggy::experiments::zeroPolicy(7, 0.004);
  ASSERT_EQ(zero.steps(), 7);
  EXPECT_TRUE(zero.allFinite());
  EXPECT_TRUE(zero.evaluate(3, doggy::problems::State::Constant(0.5)).isZero());

  const doggy::robot::RobotParameters& plant = doggy::test::shippedParameters();
  const auto no_damping = doggy::experiments::controllerParameters(plant, {false, true});
  EXPECT_TRUE(no_damping.joints.belt_damping_Nms_per_rad.isZero());
  EXPECT_EQ(no_damping.joints.coulomb_friction_Nm, plant.joints.coulomb_friction_Nm);
  EXPECT_EQ(no_damping.joints.belt_stiffness_Nm_per_rad, plant.joints.belt_stiffness_Nm_per_rad);
  const auto no_friction = doggy::experiments::controllerParameters(plant, {true, false});
  EXPECT_TRUE(no_friction.joints.coulomb_friction_Nm.isZero());
  EXPECT_EQ(no_friction.joints.belt_damping_Nms_per_rad, plant.joints.belt_damping_Nms_per_rad);
}

TEST(ClosedLoopSetup, RejectsABadTaskAndBadSettings) {
  const auto& parameters = doggy::test::shippedParameters();
  doggy::problems::HitTask off_sphere = thesisTask();
  off_sphere.position_m.z() = 2.5;
  EXPECT_THROW((void)runClosedLoop(parameters, testConfig(), off_sphere, shortSettings()),
               doggy::problems::TaskError);
  doggy::problems::HitTask late = thesisTask();
  late.hit_time_s = 0.9;  // beyond the 0.8 s horizon
  EXPECT_THROW((void)runClosedLoop(parameters, testConfig(), late, shortSettings()), doggy::problems::TaskError);

  ClosedLoopSettings unknown = shortSettings();
  unknown.solver = "no-such-solver";
  EXPECT_THROW((void)runClosedLoop(parameters, testConfig(), thesisTask(), unknown), std::invalid_argument);
  ClosedLoopSettings negative = shortSettings();
  negative.computation_delay_samples = -1;
  EXPECT_THROW((void)runClosedLoop(parameters, testConfig(), thesisTask(), negative), std::invalid_argument);
  ClosedLoopSettings too_short = shortSettings();
  too_short.duration_s = 0.3;  // ends before t_d
  EXPECT_THROW((void)runClosedLoop(parameters, testConfig(), thesisTask(), too_short), std::invalid_argument);
}

// --- MPC (Pseudo Code 1) in the nominal plant -------------------------------------------------

TEST(ClosedLoopMpc, RecordsEverySampleAndEveryCameraPeriod) {
  const ClosedLoopResult& r = nominalMpc();
  ASSERT_FALSE(r.plantFailed()) << r.message();
  EXPECT_EQ(r.failed_solves, 0) << r.message();
  EXPECT_EQ(r.status(), "ok");
  // 0.7 s = 175 sample periods: rows k = 0..175, a solve at k = 0, 5, …, 170.
  ASSERT_EQ(r.samples.size(), 176u);
  ASSERT_EQ(r.solves.size(), 35u);
  EXPECT_EQ(r.hit_sample, 150);
  for (std::size_t i = 0; i < r.solves.size(); ++i) {
    EXPECT_EQ(r.solves[i].sample, static_cast<int>(5 * i));
    EXPECT_TRUE(r.solves[i].applied);
    // The remaining task: t_d shifted by the elapsed time, "wait" from t_d on.
    const int remaining = 150 - r.solves[i].sample;
    EXPECT_EQ(r.solves[i].hit_task, remaining > 0);
    if (remaining > 0) {
      EXPECT_NEAR(r.solves[i].hit_time_s, 0.004 * remaining, 1e-12);
    }
  }
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    const auto& s = r.samples[k];
    EXPECT_NEAR(s.time_s, 0.004 * static_cast<double>(k), 1e-9);
    // Zero delay: the policy computed from sample 5m runs from that very sample, at step k − 5m.
    const int solve = std::min(static_cast<int>(k) / 5, 34);
    EXPECT_EQ(s.policy_solve, solve) << "k = " << k;
    EXPECT_EQ(s.policy_index, static_cast<int>(k) - 5 * solve) << "k = " << k;
  }
  // The rest pose puts the head on top (eq. (3.1) at q = 0), and the result's hit values are
  // the samples' at n_d.
  EXPECT_NEAR((r.samples.front().head_position_m - Eigen::Vector3d(0, 0, 2.023269)).norm(), 0.0, 1e-6);
  ASSERT_TRUE(r.achieved_position_m && r.achieved_velocity_mps);
  EXPECT_EQ(*r.achieved_position_m, r.samples[150].head_position_m);
  EXPECT_EQ(*r.achieved_velocity_mps, r.samples[150].head_velocity_mps);
  EXPECT_GT(r.solve_time_median_s, 0.0);
  EXPECT_GE(r.solve_time_max_s, r.solve_time_median_s);
  EXPECT_GE(r.solve_time_total_s, r.solve_time_max_s);
}

TEST(ClosedLoopMpc, HitsTheThesisTaskInTheNominalPlant) {
  const ClosedLoopResult& r = nominalMpc();
  ASSERT_TRUE(r.position_error_m && r.velocity_error_mps);
  // Measured: |e_p| = 1.40 mm, |e_v| = 0.0049 m/s (thesis Table 5.1, full model: 2.5 mm,
  // 0.081 m/s).
  EXPECT_LT(r.position_error_m->norm(), 3e-3);
  EXPECT_LT(r.velocity_error_mps->norm(), 0.015);
  // The motion stays inside the joint limits and (nearly) the torque limit.
  EXPECT_GT(r.min_joint_limit_margin_rad, 0.0);
  EXPECT_LT(r.max_torque_over_limit_Nm, 1.0);
  // The commanded torque is produced, except where the current limit cuts it.
  for (const auto& s : r.samples) {
    for (int i = 0; i < 3; ++i) {
      if (std::abs(s.torque_command_Nm[i]) < 0.9 * r.torque_limit_Nm) {
        EXPECT_NEAR(s.motor_torque_Nm[i], s.torque_command_Nm[i], 1e-9);
      }
    }
  }
}

// --- open loop (Pseudo Code 2) and the computation delay ---------------------------------------

TEST(ClosedLoopOpenLoop, SolvesOnceAndRunsThatPolicy) {
  ClosedLoopSettings settings = shortSettings();
  settings.mode = ClosedLoopMode::kOpenLoop;
  // A converged solve: with the shipped hit weights the thesis' four full steps alone leave
  // about 1 cm (what MPC's repeated solves make up for), which says little about the loop.
  settings.solver = "tloc-ls";
  const ClosedLoopResult& r = cachedRun("open loop nominal", settings);
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_EQ(r.solves.size(), 1u);
  EXPECT_EQ(r.solves[0].sample, 0);
  for (std::size_t k = 0; k < r.samples.size(); ++k) {
    EXPECT_EQ(r.samples[k].policy_solve, 0);
    EXPECT_EQ(r.samples[k].policy_index, std::min(static_cast<int>(k), 199));  // 0.8 s = 200 steps
  }
  ASSERT_TRUE(r.position_error_m && r.velocity_error_mps);
  // The nominal plant is close to the model, so the precomputed policy's feedback suffices.
  EXPECT_LT(r.position_error_m->norm(), 3e-3);
  EXPECT_LT(r.velocity_error_mps->norm(), 0.015);
}

TEST(ClosedLoopDelay, HandsOverTheNewPolicyLateAndIsNoBetter) {
  ClosedLoopSettings settings = shortSettings();
  settings.computation_delay_samples = 2;
  const ClosedLoopResult& r = cachedRun("mpc delay 2", settings);
  ASSERT_TRUE(r.ok()) << r.message();
  // The first policy (k = 0) starts at k = 2 at its step 2; before it the zero policy runs.
  EXPECT_EQ(r.samples[0].policy_solve, -1);
  EXPECT_EQ(r.samples[1].policy_solve, -1);
  EXPECT_EQ(r.samples[2].policy_solve, 0);
  EXPECT_EQ(r.samples[2].policy_index, 2);
  // Solve m (read at k = 5m) takes over at 5m + 2; the previous one keeps running until then.
  for (int k = 5; k < 150; ++k) {
    const auto& s = r.samples[static_cast<std::size_t>(k)];
    const int phase = k % 5;
    const int expected_solve = phase < 2 ? k / 5 - 1 : k / 5;
    EXPECT_EQ(s.policy_solve, expected_solve) << "k = " << k;
    EXPECT_EQ(s.policy_index, k - 5 * expected_solve) << "k = " << k;
  }
  ASSERT_TRUE(r.position_error_m && r.velocity_error_mps);
  // Measured: |e_p| = 1.94 mm, |e_v| = 0.0063 m/s for 8 ms of delay (zero delay: 1.40 mm,
  // 0.0049 m/s) — still on target, as the nominal plant has little to correct, and not better
  // than zero delay by a wide margin.
  EXPECT_LT(r.position_error_m->norm(), 4e-3);
  EXPECT_LT(r.velocity_error_mps->norm(), 0.02);
  EXPECT_GT(combinedError(r), 0.5 * combinedError(nominalMpc()));
}

// --- Table 5.1: the controller's model without belt damping -----------------------------------

TEST(ClosedLoopModelVariant, NeglectingTheDampingIsWorseThanTheFullModel) {
  ClosedLoopSettings settings = shortSettings();
  settings.model.belt_damping = false;
  const ClosedLoopResult& r = cachedRun("mpc no damping", settings);
  ASSERT_FALSE(r.plantFailed()) << r.message();
  ASSERT_TRUE(r.position_error_m && r.velocity_error_mps);
  const ClosedLoopResult& full = nominalMpc();
  // The thesis' key message of §5.5.2 (Table 5.1, friction kept: 25.6 mm / 0.264 m/s without
  // damping against 2.5 mm / 0.081 m/s with the full model). Measured here: 2.85 mm /
  // 0.029 m/s against 1.40 mm / 0.0049 m/s — worse in both, by less than in the thesis (our
  // damping estimate d_s is small, a damping ratio of about 0.1).
  EXPECT_GT(r.position_error_m->norm(), full.position_error_m->norm());
  EXPECT_GT(r.velocity_error_mps->norm(), full.velocity_error_mps->norm());
  EXPECT_GT(combinedError(r), 1.5 * combinedError(full));
}

}  // namespace

namespace {

// --- redundancy (thesis §5.4.2, §5.5.1) ------------------------------------------------------

TEST(ClosedLoopRedundancy, TurnsTheYawWhenRollAloneCannotReachAndKeepsEveryJointInside) {
  // p_d 50° from the vertical, 70° round from +x towards +y: with the yaw at zero the roll would
  // need asin(sin 50° sin 70°) = 46° (limit 35°), so only a turned yaw (≈ 70°) reaches it.
  const auto& p = doggy::test::shippedParameters();
  doggy::problems::HitTask task;
  task.hit_time_s = kHitTime_s;
  const double elevation = 50.0 * std::numbers::pi / 180.0, azimuth = 70.0 * std::numbers::pi / 180.0;
  task.position_m = doggy::robot::pitchRollPivot(p.geometry) +
                    p.geometry.roll_to_head_m * Eigen::Vector3d(std::sin(elevation) * std::cos(azimuth),
                                                                std::sin(elevation) * std::sin(azimuth),
                                                                std::cos(elevation));
  task.velocity_mps.setZero();
  const ClosedLoopResult r = runClosedLoop(p, testConfig(), task, shortSettings());
  ASSERT_TRUE(r.ok()) << r.message();
  ASSERT_TRUE(r.position_error_m.has_value());
  const auto& hit = r.samples[static_cast<std::size_t>(r.hit_sample)].state;
  std::printf("[ measured ] redundancy: yaw %.1f deg, pitch %.1f deg, roll %.1f deg at t_d, |e_p| = %.2f mm, "
              "min joint-limit margin %.3f rad\n",
              hit(2) * 180 / std::numbers::pi, hit(3) * 180 / std::numbers::pi, hit(4) * 180 / std::numbers::pi, 1e3 * r.position_error_m->norm(),
              r.min_joint_limit_margin_rad);
  EXPECT_GT(std::abs(hit(2)), 0.5);           // the yaw turned (plant layout: q1 at index 2)
  EXPECT_GE(r.min_joint_limit_margin_rad, 0.0);  // every joint stayed inside its range
  EXPECT_LT(r.position_error_m->norm(), 0.02);
}

}  // namespace

// --- the firmware in the loop (software in the loop) ----------------------------------------------

// The firmware core runs the 250 Hz loop from the plant's sensors: no fallback, every frame and
// step accepted, the estimate close to the truth, and the hit within a millimetre or two — by MPC
// and by an open-loop policy, which the PC must stream too (the schedule holds 32 samples).
TEST(ClosedLoopFirmware, SoftwareInTheLoopHitsByMpcAndOpenLoop) {
  for (const ClosedLoopMode mode : {ClosedLoopMode::kMpc, ClosedLoopMode::kOpenLoop}) {
    ClosedLoopSettings settings = shortSettings();
    settings.mode = mode;
    settings.solver = mode == ClosedLoopMode::kMpc ? "tloc" : "tloc-ls";
    settings.firmware = doggy::experiments::FirmwareLoop::kSil;
    const ClosedLoopResult& r = cachedRun(std::string("sil ") + doggy::experiments::toString(mode), settings);
    ASSERT_TRUE(r.ok()) << r.message();
    ASSERT_TRUE(r.firmware.has_value());
    const doggy::experiments::FirmwareRunReport& f = *r.firmware;
    EXPECT_EQ(f.counters.fallbacks, 0U);
    EXPECT_EQ(f.samples_in_fallback, 0);
    EXPECT_EQ(f.samples_idle, 0);
    EXPECT_EQ(f.counters.messages_rejected, 0U);
    EXPECT_EQ(f.counters.estimator_resets, 0U);
    EXPECT_GT(f.counters.gain_steps_accepted, 0U);
    EXPECT_LT(f.rms_error(0), 2e-3);   // link angles, rad
    EXPECT_LT(f.rms_error(2), 1e-4);   // motor angles, rad: the encoders
    EXPECT_LT(r.position_error_m->norm(), 2e-3) << doggy::experiments::toString(mode);
    // Every sample's controller state is the firmware's estimate, not the truth.
    EXPECT_NE(r.samples[100].controller_state, doggy::robot::toRigidState(r.samples[100].state));
  }
}

// Issue 15 §1: random goals of seed 2 (doggy reproduce random-goals --seed 2). Before the
// thesis mode caught its diverging full steps, goal 6 (issued at t = 6.04 s) diverged ("the
// prediction diverged"), a finite but wild policy (cost 1e77, 3.8e8 N m predicted) was applied and
// then replayed by 397 failed solves: the joints wound 43 rad past their limits. With the damping:
// 0 failed solves, joint margin 0.054 rad, mean |Δp| ≤ 0.26 mm per axis (14 s).
TEST(ClosedLoopRandomGoals, TheThesisIterationCatchesItsDivergenceAtANewGoal) {
  const auto& parameters = doggy::test::shippedParameters();
  const doggy::problems::BattingConfig config =
      doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
  doggy::experiments::GoalSequenceSettings settings;
  settings.loop.solver = "tloc";
  settings.loop.duration_s = 7.0;  // goal 6 is issued at 6.04 s and hit at 6.41 s
  doggy::problems::RandomTaskGenerator generator(parameters, 2, doggy::problems::RandomTaskRanges{});
  const auto sequence = doggy::experiments::runGoalSequence(
      parameters, config, [&generator] { return generator.next(); }, settings);
  EXPECT_EQ(sequence.run.failed_solves, 0) << sequence.run.message();
  EXPECT_GT(sequence.run.min_joint_limit_margin_rad, 0.0);
  int damped = 0;
  for (const auto& solve : sequence.run.solves) damped += solve.damped_steps;
  EXPECT_GE(damped, 1);  // goal 6's first full step is the one caught
  ASSERT_GE(sequence.goals.size(), 6U);
  for (const auto& goal : sequence.goals) {
    if (!goal.reached) continue;
    EXPECT_LT(goal.position_error_m.cwiseAbs().maxCoeff(), 2e-3) << "goal issued at " << goal.issue_time_s;
  }
}

// --- the policy guard (issue 15 §1, docs/safety.md) -------------------------------------------------

namespace {

/// Random goals of `seed` for `duration_s` by tloc-ls on one RK4 substep per sample: the solver
/// this repository knows to diverge (docs/safety.md), with or without the guard.
doggy::experiments::GoalSequenceResult oneSubstepTlocLs(std::uint64_t seed, double duration_s, bool guard) {
  const auto& parameters = doggy::test::shippedParameters();
  doggy::problems::BattingConfig config =
      doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
  config.model_substeps = 1;
  doggy::experiments::GoalSequenceSettings settings;
  settings.loop.solver = "tloc-ls";
  settings.loop.duration_s = duration_s;
  settings.loop.guard_policies = guard;
  doggy::problems::RandomTaskGenerator generator(parameters, seed, doggy::problems::RandomTaskRanges{});
  return doggy::experiments::runGoalSequence(parameters, config, [&generator] { return generator.next(); },
                                             settings);
}

}  // namespace

// tloc-ls on one substep fails again and again from t ≈ 1 s on random goals of seed 2. Without the
// guard (the loop as it was before the guard) the previous shifted policy was replayed after
// every failed solve: about 400 failures, the joints tens of rad past their range, 10⁷ N m
// commanded. With it, after a failed solve whose previous policy no longer covers the next
// period the loop holds the pose: a few failures, one hold, every joint inside its range, about
// 1000 N m at most (the hold's feedback on a fast joint; the current limit clips it). The figures
// of docs/safety.md are printed.
TEST(ClosedLoopPolicyGuard, AFailingSolverNoLongerWindsTheJointsThroughTheirRange) {
  const auto unguarded = oneSubstepTlocLs(2, 8.0, false);
  EXPECT_LT(unguarded.run.min_joint_limit_margin_rad, -1.0);  // the runaway the guard prevents
  EXPECT_EQ(unguarded.run.hold_pose_entries, 0);

  const auto guarded = oneSubstepTlocLs(2, 8.0, true);
  std::printf("[ figure ] unguarded: %d failed solves, joints %.3g rad past their range, %.3g N m commanded; "
              "guarded: %d failed solves, %d holds, joint margin %.3f rad, %.4g N m commanded\n",
              unguarded.run.failed_solves, -unguarded.run.min_joint_limit_margin_rad,
              unguarded.run.maxAbsTorqueCommand_Nm(), guarded.run.failed_solves, guarded.run.hold_pose_entries,
              guarded.run.min_joint_limit_margin_rad, guarded.run.maxAbsTorqueCommand_Nm());
  EXPECT_GE(guarded.run.hold_pose_entries, 1);
  EXPECT_GT(guarded.run.min_joint_limit_margin_rad, 0.0);
  EXPECT_LT(guarded.run.maxAbsTorqueCommand_Nm(), 2000.0);
  EXPECT_GT(guarded.run.samples_holding_pose, 0);
  for (const auto& solve : guarded.run.solves) {
    if (!solve.applied) {
      EXPECT_TRUE(solve.fallback == "kept" || solve.fallback == "hold") << solve.fallback;
    }
  }
}

// The thesis TLOC's unconverged first solve of seed 6's second goal plans a feed-forward spike
// of 276 N m (10.8 τ_lim, τ_lim = 25.5 N m; doggy reproduce random-goals --seed 6); the guard
// refuses it and the previous policy goes on, at no cost in accuracy (14 s: mean |Δp| ≤ 0.26 mm
// per axis, max |u| 207 N m instead of 276 N m).
TEST(ClosedLoopPolicyGuard, AFeedForwardSpikeIsRefusedAndThePreviousPolicyGoesOn) {
  const auto& parameters = doggy::test::shippedParameters();
  const doggy::problems::BattingConfig config =
      doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
  doggy::experiments::GoalSequenceSettings settings;
  settings.loop.solver = "tloc";
  settings.loop.duration_s = 2.0;  // the refusal is at t = 0.96 s (goal 2)
  doggy::problems::RandomTaskGenerator generator(parameters, 6, doggy::problems::RandomTaskRanges{});
  const auto sequence = doggy::experiments::runGoalSequence(
      parameters, config, [&generator] { return generator.next(); }, settings);
  const ClosedLoopResult& r = sequence.run;
  EXPECT_TRUE(r.ok()) << r.message();  // a refusal covered by the previous policy is no failure
  ASSERT_EQ(r.refused_policies, 1);
  EXPECT_EQ(r.kept_policies, 1);
  EXPECT_EQ(r.hold_pose_entries, 0);
  EXPECT_NE(r.guardReport().find("refused 1 of"), std::string::npos) << r.guardReport();
  const double tau_lim = r.torque_limit_Nm;
  for (const auto& solve : r.solves) {
    if (!solve.refused) continue;
    EXPECT_EQ(solve.guard.refusal, doggy::solvers::PolicyRefusal::kPlayedFeedForward);
    EXPECT_GT(solve.guard.played_feed_forward_Nm, 10.0 * tau_lim);
    EXPECT_EQ(solve.fallback, "kept");
  }
  EXPECT_LT(r.maxAbsTorqueCommand_Nm(), 10.0 * tau_lim);
  for (const auto& goal : sequence.goals) {
    if (goal.reached) {
      EXPECT_LT(goal.position_error_m.cwiseAbs().maxCoeff(), 2e-3);
    }
  }
}
