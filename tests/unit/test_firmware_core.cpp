// The firmware core on the host (firmware/core): its float trigonometry, the gain schedule of
// thesis ch. 7, the mode logic (fallback timing, recovery), the joint-range guard and the output
// guard (|p| ≤ 1, |p − p_0| ≤ Δp_max, never non-finite). Only doggy::fw_core: the same code the
// Cortex-M4 runs. The model-level checks (gyro maps against the robot chain, the Kalman filter
// on the plant) are in test_firmware_model.cpp.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "doggy/fw/firmware.hpp"
#include "doggy/fw/gain_schedule.hpp"
#include "doggy/fw/gyro_model.hpp"
#include "doggy/fw/joint_range_guard.hpp"
#include "doggy/fw/link_messages.hpp"

namespace {

using namespace doggy::fw;

TEST(FirmwareSinCos, MatchesTheLibraryToFloatPrecision) {
  std::mt19937 g(3);
  std::uniform_real_distribution<double> angle(-60.0, 60.0);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const double a = i < 1000 ? -3.2 + 6.4 * i / 1000.0 : angle(g);
    const auto af = static_cast<float>(a);
    float s = 0.0F, c = 0.0F;
    sinCos(af, s, c);
    worst = std::max({worst, std::abs(static_cast<double>(s) - std::sin(static_cast<double>(af))),
                      std::abs(static_cast<double>(c) - std::cos(static_cast<double>(af)))});
  }
  EXPECT_LT(worst, 4e-7);
}

TEST(FirmwareIsFinite, AcceptsEveryFiniteFloatAndNothingElse) {
  // The largest floats are finite too (a range check at 3.4e38 got them wrong).
  for (float v : {0.0F, -0.0F, 1e-45F, 1.0F, -2.5e30F, std::numeric_limits<float>::max(),
                  std::numeric_limits<float>::lowest(), std::numeric_limits<float>::denorm_min()}) {
    EXPECT_TRUE(isFinite(v)) << v;
  }
  for (float v : {std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(),
                  std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::quiet_NaN()}) {
    EXPECT_FALSE(isFinite(v)) << v;
  }
}

GainStep constantStep(float u_ff) {
  GainStep step{};
  for (float& u : step.u_ff_Nm) u = u_ff;
  return step;
}

TEST(GainSchedule, FramesReplaceTheOverlappingTailAndDropThePast) {
  GainSchedule schedule;
  std::vector<GainStep> a(10, constantStep(1.0F)), b(10, constantStep(2.0F));
  auto r = schedule.insert(100, a.data(), 10, 100);
  EXPECT_EQ(r.accepted, 10U);
  EXPECT_EQ(schedule.begin(), 100U);
  EXPECT_EQ(schedule.end(), 110U);
  // PC1 line 14: the next frame 5 samples later replaces samples 105.. and extends to 115.
  r = schedule.insert(105, b.data(), 10, 103);
  EXPECT_EQ(r.accepted, 10U);
  EXPECT_EQ(schedule.end(), 115U);
  EXPECT_EQ(schedule.find(104)->u_ff_Nm[0], 1.0F);
  EXPECT_EQ(schedule.find(105)->u_ff_Nm[0], 2.0F);
  EXPECT_EQ(schedule.find(114)->u_ff_Nm[0], 2.0F);
  EXPECT_EQ(schedule.find(115), nullptr);
  EXPECT_EQ(schedule.find(102), nullptr);  // before `now` when the frame came: dropped
  // A frame arriving late: its first steps are for samples already past (thesis ch. 7, step 3).
  r = schedule.insert(108, a.data(), 10, 111);
  EXPECT_EQ(r.stale, 3U);
  EXPECT_EQ(r.accepted, 7U);
  EXPECT_EQ(schedule.find(111)->u_ff_Nm[0], 1.0F);
  EXPECT_EQ(schedule.end(), 118U);
  // A frame wholly in the past changes nothing.
  r = schedule.insert(90, b.data(), 10, 111);
  EXPECT_EQ(r.accepted, 0U);
  EXPECT_EQ(r.stale, 10U);
  EXPECT_EQ(schedule.end(), 118U);
  // A gap: the new frame becomes the schedule.
  r = schedule.insert(200, b.data(), 10, 112);
  EXPECT_EQ(schedule.begin(), 200U);
  EXPECT_EQ(schedule.find(117), nullptr);
  EXPECT_EQ(schedule.find(209)->u_ff_Nm[0], 2.0F);
}

TEST(GainSchedule, NeverHoldsMoreThanItsCapacityAndSurvivesTheCounterWrap) {
  GainSchedule schedule;
  std::vector<GainStep> steps(10);
  std::uint32_t first = 0xFFFFFFF0U;
  for (int frame = 0; frame < 10; ++frame, first += 10) {
    for (int i = 0; i < 10; ++i) steps[static_cast<std::size_t>(i)] = constantStep(static_cast<float>(frame * 10 + i));
    schedule.insert(first, steps.data(), 10, 0xFFFFFFF0U);
  }
  EXPECT_EQ(schedule.end() - schedule.begin(), GainSchedule::kCapacity);
  EXPECT_EQ(schedule.end(), 0xFFFFFFF0U + 100U);
  for (std::uint32_t s = schedule.begin(); s != schedule.end(); ++s) {
    ASSERT_NE(schedule.find(s), nullptr);
    EXPECT_EQ(schedule.find(s)->u_ff_Nm[0], static_cast<float>(s - 0xFFFFFFF0U));
  }
  EXPECT_EQ(schedule.find(schedule.begin() - 1), nullptr);
}

// A configuration with the shipped robot's orders of magnitude (no robot model needed here).
FirmwareConfig testConfig() {
  FirmwareConfig c{};
  c.sample_time_s = 0.004F;
  c.encoder_resolution_rad = 7.46e-5F;
  c.supply_voltage_V = 32.0F;
  c.resistance_ohm = 1.28F;
  c.current_limit_A = 5.0F;
  c.back_emf_pwm_s_per_rad = 0.15959F;
  c.brake_resistance_ohm = 10.0F;
  EstimatorConfig& e = c.estimator;
  for (int i = 0; i < 5; ++i) {
    e.link_inertia_inverse_per_kgm2[i][i] = i < 2 ? 0.2F : 2.0F;
    e.stiffness_Nm_per_rad[i] = i < 2 ? 8000.0F : 200.0F;
    e.damping_Nms_per_rad[i] = i < 2 ? 8.0F : 1.5F;
  }
  for (int i = 0; i < 3; ++i) {
    e.body_gyro_mounting[i][i] = 1.0F;
    e.head_gyro_mounting[i][i] = 1.0F;
  }
  for (int i = 0; i < kEstimatorStates; ++i) {
    e.process_noise_std[i] = (i >= 5 && i < 10) || i >= 13 ? 0.05F : 1e-6F;
    e.initial_std[i] = 1e-3F;
  }
  e.encoder_noise_std_rad = 2e-5F;
  e.body_gyro_noise_std_rad_per_s = 2e-3F;
  e.head_gyro_noise_std_rad_per_s = 2e-3F;
  e.gate_sigma = 10.0F;
  e.max_variance = 100.0F;
  for (int i = 0; i < 3; ++i) {
    c.fallback_gain[i][i] = 60.0F;      // angle
    c.fallback_gain[i][3 + i] = 5.0F;   // rate
  }
  c.bumpless_decay_per_sample = 0.92F;
  // The shipped range (±150°, ±60°, ±35°) and guard figures of its order.
  const float upper_rad[3] = {2.618F, 1.047F, 0.611F};
  const float brake_deceleration_rad_per_s2[3] = {9.0F, 30.0F, 22.0F};
  for (int i = 0; i < 3; ++i) {
    c.joint_range.lower_limit_rad[i] = -upper_rad[i];
    c.joint_range.upper_limit_rad[i] = upper_rad[i];
    c.joint_range.margin_rad[i] = 0.04F;
    c.joint_range.brake_deceleration_rad_per_s2[i] = brake_deceleration_rad_per_s2[i];
  }
  c.link_timeout_samples = 15;
  c.recovery_frames = 3;
  return c;
}

// The PC side of a test: frames into the firmware, one step per sample.
class Bench {
 public:
  Bench() : firmware_(std::make_unique<Firmware>(0xB007U)), config_(testConfig()) { send(MessageType::kConfig, config_); }

  template <class Message>
  void send(MessageType type, const Message& message, bool corrupt = false) {
    std::vector<std::uint8_t> frame(maxEncodedFrameSize(Firmware::kMaxPayload));
    const std::size_t n = encodeMessageFrame<Firmware::kMaxPayload>(type, sequence_[static_cast<int>(type)]++, 0x9C0U,
                                                                    message, frame.data(), frame.size());
    ASSERT_GT(n, 0U);
    if (corrupt) frame[n / 2] ^= 0x10U;
    firmware_->receive(frame.data(), n);
  }
  void gains(std::uint32_t first, int count, float u_ff = 1.0F, float bad = 0.0F) {
    GainsMessage m;
    m.first_sample = first;
    m.count = static_cast<std::uint8_t>(count);
    for (int i = 0; i < count; ++i) m.steps[i] = constantStep(u_ff);
    if (bad != 0.0F) m.steps[count - 1].gain[1][4] = bad;
    send(MessageType::kGains, m);
  }
  void mode(Mode requested) { send(MessageType::kMode, ModeMessage{requested}); }
  StepOutput step(const SensorSample& s = {}) { return firmware_->step(s); }
  Firmware& fw() { return *firmware_; }
  const FirmwareConfig& config() const { return config_; }

 private:
  std::unique_ptr<Firmware> firmware_;
  FirmwareConfig config_;
  std::uint16_t sequence_[8] = {};
};

TEST(Firmware, WaitsIdleForItsConfigurationAndPlaysTheSchedule) {
  Firmware unconfigured(1);
  EXPECT_FALSE(unconfigured.configured());
  const StepOutput idle = unconfigured.step({});
  EXPECT_EQ(idle.mode, Mode::kIdle);
  EXPECT_EQ(idle.pwm[0], 0.0F);

  Bench bench;
  EXPECT_TRUE(bench.fw().configured());
  bench.gains(0, 10, 2.0F);
  bench.mode(Mode::kSchedule);
  const StepOutput out = bench.step();
  EXPECT_EQ(out.mode, Mode::kSchedule);
  EXPECT_FLOAT_EQ(out.torque_command_Nm[0], 2.0F);  // u_ff at rest, x = x_ref = 0
  // p = u / (k_pwm U_max) at θ̇ = 0 (eq. (3.12) inverted)
  const auto motor = makeMotorDriverConstants(32.0F, 1.28F, 5.0F, 0.15959F);
  EXPECT_NEAR(out.pwm[0], 2.0F / (motor.pwm_per_volt_torque_Nm_per_V * 32.0F), 1e-6F);
  EXPECT_EQ(bench.fw().counters().gain_steps_accepted, 10U);
}

// Thesis §5.5.4: a whole policy compiled in plays from the sample the schedule is requested at,
// step i at that sample + i, needs no link, refuses GAINS, ends in the fallback controller, and
// plays again from step 0 after MODE idle; a non-finite compiled-in step is refused up front.
TEST(Firmware, PlaysACompiledInScheduleFromTheRequestThenFallsBack) {
  constexpr std::uint32_t kSteps = 40;  // longer than the ring: played in place, not copied
  std::vector<GainStep> steps(kSteps);
  for (std::uint32_t i = 0; i < kSteps; ++i) steps[i] = constantStep(0.1F * static_cast<float>(i + 1));
  Bench bench;
  std::vector<GainStep> bad = steps;
  bad[7].x_ref[3] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(bench.fw().setCompiledInSchedule(bad.data(), kSteps));
  EXPECT_FALSE(bench.fw().hasCompiledInSchedule());
  ASSERT_TRUE(bench.fw().setCompiledInSchedule(steps.data(), kSteps));

  for (int i = 0; i < 3; ++i) EXPECT_EQ(bench.step().mode, Mode::kIdle);  // not requested yet
  const std::uint32_t rejected = bench.fw().counters().messages_rejected;
  bench.gains(bench.fw().sample(), 10, 9.0F);  // refused: the compiled-in schedule is the only one
  EXPECT_EQ(bench.fw().counters().messages_rejected, rejected + 1);
  bench.mode(Mode::kSchedule);
  for (std::uint32_t i = 0; i < kSteps; ++i) {  // no frame at all while it plays: no link timeout
    const StepOutput out = bench.step();
    ASSERT_EQ(out.mode, Mode::kSchedule) << "step " << i;
    EXPECT_FLOAT_EQ(out.torque_command_Nm[0], 0.1F * static_cast<float>(i + 1)) << "step " << i;
  }
  EXPECT_EQ(bench.step().mode, Mode::kFallback);
  EXPECT_EQ(bench.fw().fallbackReason(), FallbackReason::kScheduleEnded);
  EXPECT_EQ(bench.step().mode, Mode::kFallback);  // stays: no frames can bring it back

  bench.mode(Mode::kIdle);
  EXPECT_EQ(bench.step().mode, Mode::kIdle);
  bench.mode(Mode::kSchedule);
  const StepOutput again = bench.step();
  EXPECT_EQ(again.mode, Mode::kSchedule);
  EXPECT_FLOAT_EQ(again.torque_command_Nm[0], 0.1F);  // from step 0 again
}

TEST(Firmware, RefusesAConfigurationWhileRunning) {
  Bench bench;
  bench.gains(0, 10);
  bench.mode(Mode::kSchedule);
  bench.step();
  FirmwareConfig changed = bench.config();
  changed.supply_voltage_V = 12.0F;
  const std::uint32_t rejected = bench.fw().counters().messages_rejected;
  bench.send(MessageType::kConfig, changed);
  EXPECT_EQ(bench.fw().counters().messages_rejected, rejected + 1);
}

// The fallback timing: over many random loss times, fallback engages no later than one
// step after the last valid gain, the link timeout, or a bad value.
TEST(Firmware, FallbackEngagesWithinOneStepOfEveryCause) {
  std::mt19937 g(11);
  for (int trial = 0; trial < 300; ++trial) {
    Bench bench;
    const int cause = trial % 3;
    const auto loss = static_cast<std::uint32_t>(std::uniform_int_distribution<int>(1, 60)(g));
    bench.gains(0, 10);
    bench.mode(Mode::kSchedule);
    std::uint32_t expected_by = 0;  // the sample at which fallback must be active
    FallbackReason expected_reason = FallbackReason::kNone;
    for (std::uint32_t k = 0; k < 200; ++k) {
      const bool frames_flow = k < loss;
      if (k % 5 == 0 && frames_flow) {
        bench.gains(k + 1, 10);
        // Cause 0 tests the timeout: the PC sends a second frame, so the schedule outlasts it.
        if (cause == 0) bench.gains(k + 11, 10);
      }
      if (cause == 2 && k == loss) {
        bench.gains(k + 1, 10, 1.0F, std::numeric_limits<float>::quiet_NaN());
        expected_by = k;  // the frame arrives before this sample's step, which must fall back
        expected_reason = FallbackReason::kNonFinite;
      }
      if (cause == 1 && !frames_flow) bench.send(MessageType::kHeartbeat, HeartbeatMessage{k});
      const StepOutput out = bench.step();
      for (float p : out.pwm) ASSERT_TRUE(std::isfinite(p));
      if (cause == 0 && expected_by == 0 && !frames_flow) {
        // Silence from `loss` on: the schedule covers the last frame's sample + 20, the link
        // timeout ends after the last frame + link_timeout_samples.
        const std::uint32_t last_frame = (loss - 1) / 5 * 5;
        expected_by = last_frame + bench.config().link_timeout_samples + 1;
        expected_reason = FallbackReason::kLinkTimeout;
      }
      // (cause 1: heartbeats keep the link alive, but no more gains come: the schedule runs out.)
      if (cause == 1 && expected_by == 0 && !frames_flow) {
        const std::uint32_t last_frame = (loss - 1) / 5 * 5;
        expected_by = last_frame + 11;  // the first sample without a step
        expected_reason = FallbackReason::kScheduleEnded;
      }
      if (expected_by != 0 && k < expected_by) {
        ASSERT_EQ(out.mode, Mode::kSchedule) << "trial " << trial << " k " << k;
      }
      if (expected_by != 0 && k >= expected_by) {
        ASSERT_EQ(out.mode, Mode::kFallback) << "trial " << trial << " cause " << cause << " k " << k;
        ASSERT_EQ(bench.fw().fallbackReason(), expected_reason);
        break;
      }
    }
    ASSERT_NE(expected_by, 0U);
    EXPECT_EQ(bench.fw().counters().fallbacks, 1U);
  }
}

TEST(Firmware, FallbackIsBumplessAndLeftOnlyAfterConsecutiveValidFrames) {
  Bench bench;
  bench.gains(0, 10, 3.0F);
  bench.mode(Mode::kSchedule);
  StepOutput out;
  for (std::uint32_t k = 0; k < 10; ++k) out = bench.step();
  EXPECT_EQ(out.mode, Mode::kSchedule);
  const float before = out.torque_command_Nm[0];
  out = bench.step();  // sample 10: no step
  EXPECT_EQ(out.mode, Mode::kFallback);
  EXPECT_NEAR(out.torque_command_Nm[0], before, 1e-5F);  // bumpless: starts at the last command
  for (int k = 0; k < 100; ++k) out = bench.step();
  EXPECT_LT(std::abs(out.torque_command_Nm[0]), 0.01F);  // the offset decayed; at rest u_fb = 0
  // One or two frames are not enough; the third consecutive one brings the schedule back.
  std::uint32_t k = bench.fw().sample();
  bench.gains(k, 10);
  EXPECT_EQ(bench.step().mode, Mode::kFallback);
  ++k;
  bench.gains(k, 10);
  EXPECT_EQ(bench.step().mode, Mode::kFallback);
  ++k;
  bench.gains(k, 10);
  EXPECT_EQ(bench.step().mode, Mode::kSchedule);
}

// --- the joint-range guard (docs/firmware.md, "Joint-range guard") -----------------------------

// A control state x = (q, q̇, θ, θ̇) with `joint` at angle q and rate q̇ (its motor alike) and the
// other joints at rest at 0.
std::array<float, kControlStates> jointAt(int joint, float q_rad, float rate_rad_per_s) {
  std::array<float, kControlStates> x{};
  x[static_cast<std::size_t>(joint)] = q_rad;
  x[static_cast<std::size_t>(kJoints + joint)] = rate_rad_per_s;
  x[static_cast<std::size_t>(2 * kJoints + joint)] = q_rad;
  x[static_cast<std::size_t>(3 * kJoints + joint)] = rate_rad_per_s;
  return x;
}

// The limit less the margin on the side `outward` (+1 upper, −1 lower) points to.
float guardedLimit_rad(const JointRangeGuardConfig& range, int joint, float outward) {
  return outward > 0.0F ? range.upper_limit_rad[joint] - range.margin_rad[joint]
                        : range.lower_limit_rad[joint] + range.margin_rad[joint];
}

TEST(JointRangeGuard, BrakesFromTheStoppingPointCrossingOnNotBefore) {
  const JointRangeGuardConfig range = testConfig().joint_range;
  JointRangeGuard guard;
  guard.configure(range);
  for (int joint = 0; joint < kJoints; ++joint) {
    const std::uint32_t this_joint = 1U << joint;
    const float half_inverse_deceleration_s2_per_rad = 0.5F / range.brake_deceleration_rad_per_s2[joint];
    EXPECT_NEAR(guard.stoppingPoint_rad(jointAt(joint, 0.1F, -2.0F).data(), joint),
                0.1F - 4.0F * half_inverse_deceleration_s2_per_rad, 1e-6F);
    for (const float speed_rad_per_s : {0.3F, 1.0F, 3.0F, 6.0F}) {
      for (const float outward : {1.0F, -1.0F}) {
        const float rate_rad_per_s = outward * speed_rad_per_s;
        // Where q + q̇|q̇|/(2 a_brake) reaches the guarded limit.
        const float crossing_rad = guardedLimit_rad(range, joint, outward) -
                                   rate_rad_per_s * speed_rad_per_s * half_inverse_deceleration_s2_per_rad;
        const float before_rad = crossing_rad - outward * 1e-3F, after_rad = crossing_rad + outward * 1e-3F;
        EXPECT_EQ(guard.jointsToBrake(jointAt(joint, before_rad, rate_rad_per_s).data()), 0U) << joint;
        EXPECT_EQ(guard.jointsToBrake(jointAt(joint, after_rad, rate_rad_per_s).data()), this_joint) << joint;
        // Inward from the guarded limit never brakes (at these speeds the other limit is far);
        // outward beyond the limit itself always does.
        const float guarded_rad = guardedLimit_rad(range, joint, outward);
        EXPECT_EQ(guard.jointsToBrake(jointAt(joint, guarded_rad, -rate_rad_per_s).data()), 0U) << joint;
        const float beyond_rad = guarded_rad + outward * 0.2F;
        EXPECT_EQ(guard.jointsToBrake(jointAt(joint, beyond_rad, rate_rad_per_s).data()), this_joint) << joint;
        EXPECT_EQ(guard.jointsToBrake(jointAt(joint, beyond_rad, -rate_rad_per_s).data()), 0U) << joint;
      }
    }
    // At rest at the limit: nothing to brake (the hold law moves the joint back).
    EXPECT_EQ(guard.jointsToBrake(jointAt(joint, range.upper_limit_rad[joint], 0.0F).data()), 0U);
  }
  // Every joint at once; a NaN in the estimate brakes nothing (the estimator's guard resets it).
  std::array<float, kControlStates> x{};
  for (int i = 0; i < kJoints; ++i) {
    x[static_cast<std::size_t>(i)] = range.upper_limit_rad[i];
    x[static_cast<std::size_t>(kJoints + i)] = 1.0F;
  }
  EXPECT_EQ(guard.jointsToBrake(x.data()), 0b111U);
  x[kJoints + 1] = std::numeric_limits<float>::quiet_NaN();
  x[2] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(guard.jointsToBrake(x.data()), 0b001U);
}

TEST(JointRangeGuard, BrakesWithFullTorqueAgainstTheMotionOfItsJointsOnly) {
  float x[kControlStates] = {};
  x[kJoints + 0] = 2.0F;
  x[kJoints + 1] = -1.0F;
  x[kJoints + 2] = 0.5F;
  float u_Nm[kJoints] = {7.0F, 7.0F, 7.0F};
  JointRangeGuard::brake(0b011U, x, 25.0F, u_Nm);
  EXPECT_EQ(u_Nm[0], -25.0F);
  EXPECT_EQ(u_Nm[1], 25.0F);
  EXPECT_EQ(u_Nm[2], 7.0F);
}

// A robot whose links move with their motors (no belt deflection) at constant rates: the
// sensors testConfig's Kalman filter (identity gyro mountings, no bias) expects of it.
struct ConstantRateMotion {
  float start_rad[kJoints] = {};
  float rate_rad_per_s[kJoints] = {};

  float angle_rad(int joint, std::uint32_t sample) const {
    return start_rad[joint] + rate_rad_per_s[joint] * 0.004F * static_cast<float>(sample);
  }
  SensorSample sensors(std::uint32_t sample, float encoder_resolution_rad) const {
    float q_fb_rad[kBearingLinkCoordinates] = {};
    float rate_fb_rad_per_s[kBearingLinkCoordinates] = {};
    for (int i = 0; i < kJoints; ++i) {
      q_fb_rad[2 + i] = angle_rad(i, sample);
      rate_fb_rad_per_s[2 + i] = rate_rad_per_s[i];
    }
    const GyroMaps maps = gyroMaps(q_fb_rad);
    SensorSample s;
    for (int i = 0; i < kJoints; ++i) {
      s.encoder_counts[i] = static_cast<std::int32_t>(std::lround(q_fb_rad[2 + i] / encoder_resolution_rad));
      for (int j = 0; j < kBearingLinkCoordinates; ++j) {
        s.body_gyro_rad_per_s[i] += maps.body[i][j] * rate_fb_rad_per_s[j];
        s.head_gyro_rad_per_s[i] += maps.head[i][j] * rate_fb_rad_per_s[j];
      }
    }
    return s;
  }
};

// The PC's stream: the next 2·N_up steps of u_ff every N_up samples (Pseudo Code 1, line 14).
void streamGains(Bench& bench, std::uint32_t k, float u_ff_Nm) {
  if (k % kSamplesPerUpdate == 0) bench.gains(k + 1, kMaxGainStepsPerFrame, u_ff_Nm);
}

TEST(Firmware, JointRangeGuardLeavesMotionsInsideTheRangeAlone) {
  Bench bench;
  ConstantRateMotion motion;
  const float start_rad[3] = {-1.0F, -0.5F, 0.3F}, rate_rad_per_s[3] = {2.0F, 1.5F, -1.0F};
  for (int i = 0; i < kJoints; ++i) {
    motion.start_rad[i] = start_rad[i];
    motion.rate_rad_per_s[i] = rate_rad_per_s[i];
  }
  bench.gains(0, kMaxGainStepsPerFrame, 2.0F);
  bench.mode(Mode::kSchedule);
  JointRangeGuard guard;
  guard.configure(bench.config().joint_range);
  for (std::uint32_t k = 0; k < 100; ++k) {  // 0.4 s: yaw to −0.2, pitch to 0.1, roll to −0.1 rad
    streamGains(bench, k, 2.0F);
    const StepOutput out = bench.step(motion.sensors(k, bench.config().encoder_resolution_rad));
    ASSERT_EQ(out.mode, Mode::kSchedule) << "sample " << k;
    for (int i = 0; i < kJoints; ++i) EXPECT_FLOAT_EQ(out.torque_command_Nm[i], 2.0F) << "sample " << k;
  }
  EXPECT_EQ(bench.fw().counters().joint_range_activations, 0U);
  EXPECT_EQ(bench.fw().counters().fallbacks, 0U);
}

// The roll joint heads for its upper limit at 1.5 rad/s under an outward push: from the sample
// the stopping point of its estimate crosses the limit less the margin, and not before, the
// guard brakes it at full torque, and the firmware holds in fallback, through further GAINS
// frames, until MODE idle.
TEST(Firmware, JointRangeGuardBrakesAJointHeadingOutAndHoldsUntilIdle) {
  Bench bench;
  const FirmwareConfig& config = bench.config();
  const auto motor = makeMotorDriverConstants(config.supply_voltage_V, config.resistance_ohm, config.current_limit_A,
                                              config.back_emf_pwm_s_per_rad);
  JointRangeGuard guard;
  guard.configure(config.joint_range);
  const float guarded_rad = guardedLimit_rad(config.joint_range, 2, 1.0F);
  const auto estimatedStoppingPoint_rad = [&](int joint) {
    float x[kControlStates] = {};
    x[joint] = bench.fw().estimate()[KalmanFilter::kQ + 2 + joint];
    x[kJoints + joint] = bench.fw().estimate()[KalmanFilter::kQd + 2 + joint];
    return guard.stoppingPoint_rad(x, joint);
  };
  constexpr int kRoll = 2;
  ConstantRateMotion motion;
  motion.start_rad[kRoll] = 0.2F;
  motion.rate_rad_per_s[kRoll] = 1.5F;
  bench.gains(0, kMaxGainStepsPerFrame, 3.0F);
  bench.mode(Mode::kSchedule);
  std::uint32_t first_brake = 0;
  for (std::uint32_t k = 0; k < 200 && first_brake == 0; ++k) {
    streamGains(bench, k, 3.0F);
    const StepOutput out = bench.step(motion.sensors(k, config.encoder_resolution_rad));
    if (bench.fw().counters().joint_range_activations == 0) {
      ASSERT_LE(estimatedStoppingPoint_rad(kRoll), guarded_rad) << "sample " << k;
      ASSERT_EQ(out.mode, Mode::kSchedule) << "sample " << k;
      EXPECT_FLOAT_EQ(out.torque_command_Nm[kRoll], 3.0F);
      continue;
    }
    first_brake = k;
    EXPECT_GT(estimatedStoppingPoint_rad(kRoll), guarded_rad);
    EXPECT_EQ(out.mode, Mode::kFallback);
    EXPECT_EQ(bench.fw().fallbackReason(), FallbackReason::kJointRange);
    EXPECT_EQ(bench.fw().counters().fallbacks, 1U);
    EXPECT_FLOAT_EQ(out.torque_command_Nm[kRoll], -motor.torque_limit_Nm);  // full, against the motion
    const float motor_rate_rad_per_s = bench.fw().estimate()[KalmanFilter::kThetad + kRoll];
    EXPECT_NEAR(out.pwm[kRoll], pwmZero(motor, motor_rate_rad_per_s) - motor.pwm_band, 1e-6F);
  }
  ASSERT_GT(first_brake, 0U);
  // The estimate lags the true roll angle here (the filter started at rest under a moving
  // joint): the brake comes some samples after the true stopping point crossed (at 0.52 rad),
  // with the joint itself still short of the guarded limit.
  EXPECT_LT(motion.angle_rad(kRoll, first_brake), guarded_rad);

  // Still moving outward: braked every sample, counted each time.
  for (std::uint32_t k = first_brake + 1; k <= first_brake + 5; ++k) {
    streamGains(bench, k, 3.0F);
    EXPECT_FLOAT_EQ(bench.step(motion.sensors(k, config.encoder_resolution_rad)).torque_command_Nm[kRoll],
                    -motor.torque_limit_Nm);
  }
  EXPECT_EQ(bench.fw().counters().joint_range_activations, 6U);
  // Stopped: the brake lets go, the fallback law holds (pulls inward), and keeps holding through
  // more than recovery_frames valid GAINS frames.
  const SensorSample stopped = [&] {
    ConstantRateMotion at_rest;
    at_rest.start_rad[kRoll] = motion.angle_rad(kRoll, first_brake + 5);
    return at_rest.sensors(0, config.encoder_resolution_rad);
  }();
  StepOutput out;
  for (std::uint32_t k = first_brake + 6; k < first_brake + 106; ++k) {
    streamGains(bench, k, 3.0F);
    out = bench.step(stopped);
    ASSERT_EQ(out.mode, Mode::kFallback) << "sample " << k;
    ASSERT_EQ(bench.fw().fallbackReason(), FallbackReason::kJointRange);
  }
  const std::uint32_t activations = bench.fw().counters().joint_range_activations;
  EXPECT_LT(out.torque_command_Nm[kRoll], 0.0F);
  EXPECT_EQ(bench.fw().counters().fallbacks, 1U);

  // MODE idle releases the stop; a new request plays the schedule again.
  bench.mode(Mode::kIdle);
  EXPECT_EQ(bench.step(stopped).mode, Mode::kIdle);
  const std::uint32_t k = bench.fw().sample();
  bench.gains(k, kMaxGainStepsPerFrame, 3.0F);
  bench.mode(Mode::kSchedule);
  out = bench.step(stopped);
  EXPECT_EQ(out.mode, Mode::kSchedule);
  EXPECT_FLOAT_EQ(out.torque_command_Nm[kRoll], 3.0F);
  EXPECT_EQ(bench.fw().counters().joint_range_activations, activations);
}

// A configuration without a usable joint range is refused, by CONFIG and compiled in alike.
TEST(Firmware, RefusesAConfigurationWithoutAUsableJointRange) {
  const auto send = [](Firmware& firmware, const FirmwareConfig& config, std::uint16_t sequence) {
    std::vector<std::uint8_t> frame(maxEncodedFrameSize(Firmware::kMaxPayload));
    const std::size_t n = encodeMessageFrame<Firmware::kMaxPayload>(MessageType::kConfig, sequence, 0x9C0U, config,
                                                                    frame.data(), frame.size());
    ASSERT_GT(n, 0U);
    firmware.receive(frame.data(), n);
  };
  const FirmwareConfig good = testConfig();
  FirmwareConfig none = good, nan_margin = good, wide_margin = good, no_brake = good;
  none.joint_range = JointRangeGuardConfig{};
  nan_margin.joint_range.margin_rad[1] = std::numeric_limits<float>::quiet_NaN();
  wide_margin.joint_range.margin_rad[2] = 0.62F;  // more than half the roll's ±0.611 rad
  no_brake.joint_range.brake_deceleration_rad_per_s2[0] = 0.0F;
  auto firmware = std::make_unique<Firmware>(1);
  std::uint16_t sequence = 0;
  for (const FirmwareConfig* bad : {&none, &nan_margin, &wide_margin, &no_brake}) {
    send(*firmware, *bad, sequence++);
    EXPECT_FALSE(firmware->configured());
  }
  EXPECT_EQ(firmware->counters().messages_rejected, 4U);
  send(*firmware, good, sequence++);
  EXPECT_TRUE(firmware->configured());

  auto compiled_in = std::make_unique<Firmware>(2, &none);
  EXPECT_FALSE(compiled_in->configured());
  EXPECT_EQ(compiled_in->step({}).pwm[0], 0.0F);
}

TEST(Firmware, StaleAndRepeatedFramesAreRefused) {
  Bench bench;
  GainsMessage m;
  m.first_sample = 0;
  m.count = 10;
  for (auto& s : m.steps) s = constantStep(1.0F);
  std::vector<std::uint8_t> frame(maxEncodedFrameSize(Firmware::kMaxPayload));
  const std::size_t n = encodeMessageFrame<Firmware::kMaxPayload>(MessageType::kGains, 7, 0x9C0U, m, frame.data(), frame.size());
  bench.fw().receive(frame.data(), n);
  const std::uint32_t accepted = bench.fw().counters().gain_steps_accepted;
  bench.fw().receive(frame.data(), n);  // a replay of the same frame
  EXPECT_EQ(bench.fw().counters().gain_steps_accepted, accepted);
  EXPECT_GE(bench.fw().counters().messages_rejected, 1U);
}

// The property test: random and non-finite states, gains and sensor values never give
// a non-finite output, |p| ≤ 1 always, and |p − p_0| ≤ Δp_max whenever the zero-current duty
// p_0 = k_pv θ̇ is itself reachable (|p_0| ≤ 1 − Δp_max; beyond it the clamp (2.7) wins).
TEST(Firmware, OutputsStayWithinTheDriverLimitsWhateverComesIn) {
  std::mt19937 g(5);
  std::uniform_real_distribution<float> unit(-1.0F, 1.0F);
  const float specials[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                            -std::numeric_limits<float>::infinity(), 3e38F, -3e38F, 1e-40F};
  const auto wild = [&](float scale) {
    const int pick = std::uniform_int_distribution<int>(0, 19)(g);
    return pick < 6 ? specials[pick] : scale * unit(g);
  };
  const auto motor = makeMotorDriverConstants(32.0F, 1.28F, 5.0F, 0.15959F);
  int checked_band = 0;
  for (int trial = 0; trial < 200; ++trial) {
    Bench bench;
    bench.mode(Mode::kSchedule);
    for (std::uint32_t k = 0; k < 60; ++k) {
      if (k % 5 == 0) {
        GainsMessage m;
        m.first_sample = k;
        m.count = 10;
        for (auto& s : m.steps) {
          for (float& u : s.u_ff_Nm) u = wild(100.0F);
          for (auto& row : s.gain) {
            for (float& v : row) v = trial % 2 ? wild(1e3F) : 100.0F * unit(g);
          }
          for (float& v : s.x_ref) v = wild(5.0F);
        }
        bench.send(MessageType::kGains, m);
      }
      SensorSample s;
      for (auto& c : s.encoder_counts) c = std::uniform_int_distribution<std::int32_t>(-100000, 100000)(g);
      for (float& w : s.body_gyro_rad_per_s) w = wild(20.0F);
      for (float& w : s.head_gyro_rad_per_s) w = wild(20.0F);
      const StepOutput out = bench.step(s);
      const float* x = bench.fw().estimate();
      for (int i = 0; i < kEstimatorStates; ++i) ASSERT_TRUE(std::isfinite(x[i]));
      ASSERT_TRUE(std::isfinite(out.brake_duty));
      ASSERT_GE(out.brake_duty, 0.0F);
      ASSERT_LE(out.brake_duty, 1.0F);
      for (int i = 0; i < kJoints; ++i) {
        ASSERT_TRUE(std::isfinite(out.pwm[i]));
        ASSERT_LE(std::abs(out.pwm[i]), 1.0F);
        const float p0 = pwmZero(motor, x[13 + i]);
        if (std::abs(p0) <= 1.0F - motor.pwm_band && out.mode != Mode::kIdle) {
          ASSERT_LE(std::abs(out.pwm[i] - p0), motor.pwm_band * (1.0F + 1e-6F));
          ++checked_band;
        }
      }
    }
  }
  EXPECT_GT(checked_band, 10000);
}

}  // namespace
