// Delay compensation in the MPC loop (experiments/closed_loop/delay_prediction.hpp, thesis ch. 7):
// the prediction against the model rolled by hand, compensation's bookkeeping (the new policy's
// step 0 active at k + d, t_d counted from k + d), the loop's prediction against the CVODE plant's
// state at k + d, that it changes nothing bit for bit without a delay and that off keeps the
// uncompensated hand-over, that it brings the hit error with 8 ms of delay back near the zero-delay run's on
// the thesis task of Table 5.1, and that software in the loop gets GAINS from sample k + d.
//
// The runs use the shipped batting config with a 0.8 s horizon and end 0.1 s after t_d, as
// test_closed_loop does.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "closed_loop.hpp"
#include "delay_prediction.hpp"
#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/task.hpp"
#include "firmware_session.hpp"
#include "support/test_parameters.hpp"

namespace {

using doggy::experiments::ClosedLoopResult;
using doggy::experiments::ClosedLoopSettings;
using doggy::experiments::FirmwareLoop;
using doggy::experiments::predictDelayedState;
using doggy::experiments::runClosedLoop;
using State = doggy::robot::RigidModel::State;

constexpr double kHitTime_s = 0.6;

doggy::problems::HitTask thesisTask() {
  return doggy::problems::HitTask{kHitTime_s, Eigen::Vector3d(0.0, 0.0, 2.0233), Eigen::Vector3d(1.7629, 1.7629, 0.0)};
}

const doggy::problems::BattingConfig& testConfig() {
  static const doggy::problems::BattingConfig config = [] {
    doggy::problems::BattingConfig c = doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile());
    c.horizon_s = 0.8;
    return c;
  }();
  return config;
}

ClosedLoopSettings delayed(int delay_samples, bool compensation) {
  ClosedLoopSettings settings;
  settings.duration_s = kHitTime_s + 0.1;
  settings.computation_delay_samples = delay_samples;
  settings.delay_compensation = compensation;
  return settings;
}

const ClosedLoopResult& cachedRun(int delay_samples, bool compensation) {
  static std::map<std::pair<int, bool>, ClosedLoopResult> runs;
  const auto key = std::make_pair(delay_samples, compensation);
  auto found = runs.find(key);
  if (found == runs.end()) {
    found = runs.emplace(key, runClosedLoop(doggy::test::shippedParameters(), testConfig(), thesisTask(),
                                            delayed(delay_samples, compensation)))
                .first;
    const ClosedLoopResult& r = found->second;
    if (r.position_error_m) {
      std::printf("[ measured ] delay %d, compensation %s: |e_p| = %.3f mm\n", delay_samples,
                  compensation ? "on" : "off", 1e3 * r.position_error_m->norm());
    }
  }
  return found->second;
}

const doggy::robot::RigidDiscreteModel& model() {
  static const doggy::problems::BattingProblem problem(doggy::test::shippedParameters(), testConfig(), std::nullopt);
  return problem.dynamics();
}

// A law that depends on the sample and the state, so that a wrong sample index or a state not
// fed back shows.
Eigen::Vector3d testLaw(int s, const State& x) {
  return Eigen::Vector3d(0.05 * s, -0.02 * s, 0.01) - 0.3 * x.segment<3>(doggy::robot::RigidModel::kQd);
}

TEST(DelayPrediction, RollsTheModelUnderTheScheduledLaw) {
  State x0 = State::Zero();
  x0.segment<3>(doggy::robot::RigidModel::kQ) << 0.1, -0.2, 0.05;
  x0.segment<3>(doggy::robot::RigidModel::kTheta) << 0.1, -0.2, 0.05;
  x0.segment<3>(doggy::robot::RigidModel::kQd) << 0.5, 0.2, -0.3;
  x0.segment<3>(doggy::robot::RigidModel::kThetad) << 0.5, 0.2, -0.3;
  // By hand: three steps of F from sample 7, each with the law of its own sample and state.
  const State x1 = model().step(x0, testLaw(7, x0));
  const State x2 = model().step(x1, testLaw(8, x1));
  const State x3 = model().step(x2, testLaw(9, x2));
  const State predicted = predictDelayedState(model(), x0, 7, 3, testLaw);
  EXPECT_EQ(predicted, x3);
  EXPECT_GT((x3 - x0).norm(), 1e-3);  // it moved: the comparison means something
  EXPECT_EQ(predictDelayedState(model(), x0, 7, 0, testLaw), x0);
  EXPECT_THROW(predictDelayedState(model(), x0, 7, -1, testLaw), std::invalid_argument);
}

TEST(DelayCompensation, WithoutADelayItChangesNothing) {
  const ClosedLoopResult& off = cachedRun(0, false);
  const ClosedLoopResult& on = cachedRun(0, true);
  ASSERT_EQ(off.samples.size(), on.samples.size());
  for (std::size_t k = 0; k < off.samples.size(); ++k) {
    ASSERT_EQ(off.samples[k].torque_command_Nm, on.samples[k].torque_command_Nm) << "k = " << k;
    ASSERT_EQ(off.samples[k].state, on.samples[k].state) << "k = " << k;
  }
}

TEST(DelayCompensation, OffKeepsTheUncompensatedHandOver) {
  // The library's default is off: the settings without the flag are the old settings.
  ClosedLoopSettings old_settings;
  old_settings.duration_s = kHitTime_s + 0.1;
  old_settings.computation_delay_samples = 2;
  EXPECT_FALSE(old_settings.delay_compensation);
  const ClosedLoopResult& off = cachedRun(2, false);
  // The uncompensated hand-over: solve m (read at 5m) takes over at 5m + 2 at its step 2.
  for (int k = 5; k < 150; ++k) {
    const auto& s = off.samples[static_cast<std::size_t>(k)];
    const int expected_solve = k % 5 < 2 ? k / 5 - 1 : k / 5;
    ASSERT_EQ(s.policy_solve, expected_solve) << "k = " << k;
    ASSERT_EQ(s.policy_index, k - 5 * expected_solve) << "k = " << k;
  }
  for (const auto& solve : off.solves) EXPECT_EQ(solve.predicted_samples, 0);
}

TEST(DelayCompensation, TheNewPolicyStartsAtItsFirstStepDSamplesLater) {
  const ClosedLoopResult& on = cachedRun(2, true);
  ASSERT_TRUE(on.ok()) << on.message();
  for (int k = 5; k < 150; ++k) {
    const auto& s = on.samples[static_cast<std::size_t>(k)];
    const int expected_solve = k % 5 < 2 ? k / 5 - 1 : k / 5;
    ASSERT_EQ(s.policy_solve, expected_solve) << "k = " << k;
    ASSERT_EQ(s.policy_index, k - 5 * expected_solve - 2) << "k = " << k;  // index 0 at 5m + 2
  }
  // t_d counted from the predicted sample: solve m's remaining time is t_d − (5m + 2) T_s.
  const auto& second = on.solves.at(1);
  EXPECT_EQ(second.predicted_samples, 2);
  ASSERT_TRUE(second.hit_task);
  EXPECT_NEAR(second.hit_time_s, kHitTime_s - 7 * 0.004, 1e-12);
}

TEST(DelayCompensation, ThePredictionAgreesWithThePlantDSamplesLater) {
  // Two methods: the RK4 model with the pwm held (the prediction) and the CVODE plant (the run).
  const ClosedLoopResult& on = cachedRun(2, true);
  double worst_rate_error = 0.0;
  double largest_rate_change = 0.0;
  for (const auto& solve : on.solves) {
    const auto at = static_cast<std::size_t>(solve.sample + solve.predicted_samples);
    if (at >= on.samples.size()) continue;
    const State& read = on.samples[static_cast<std::size_t>(solve.sample)].controller_state;
    const State& later = on.samples[at].controller_state;
    const auto rates = [](const State& x) { return x.segment<3>(doggy::robot::RigidModel::kQd); };
    worst_rate_error = std::max(worst_rate_error, (rates(solve.start_state) - rates(later)).cwiseAbs().maxCoeff());
    largest_rate_change = std::max(largest_rate_change, (rates(later) - rates(read)).cwiseAbs().maxCoeff());
  }
  // Measured 5e-5 rad/s, while the joints' rates change by up to rad/s over the same 8 ms.
  EXPECT_LT(worst_rate_error, 5e-4);
  EXPECT_GT(largest_rate_change, 100.0 * worst_rate_error);
}

TEST(DelayCompensation, BringsTheDelayedHitBackNearTheZeroDelayOne) {
  const ClosedLoopResult& zero = cachedRun(0, false);
  const ClosedLoopResult& off = cachedRun(2, false);
  const ClosedLoopResult& on = cachedRun(2, true);
  ASSERT_TRUE(zero.position_error_m && off.position_error_m && on.position_error_m);
  const double e0 = zero.position_error_m->norm();
  const double e_off = off.position_error_m->norm();
  const double e_on = on.position_error_m->norm();
  // The delay costs accuracy without compensation (measured 1.40 → 1.94 mm) ...
  ASSERT_GT(e_off, 1.2 * e0);
  // ... and compensation recovers most of it: much closer to the zero-delay error.
  EXPECT_LT(std::abs(e_on - e0), 0.5 * std::abs(e_off - e0));
}

// The PC's GAINS frames, read off the bytes it writes to the in-process firmware.
class RecordingFirmware final : public doggy::experiments::FirmwareTransport {
 public:
  explicit RecordingFirmware(std::vector<std::uint32_t>& first_samples)
      : core_(0x5110B007U), first_samples_(first_samples), decoder_(std::make_unique<Decoder>()) {}
  void write(const std::uint8_t* data, std::size_t size) override {
    for (std::size_t i = 0; i < size; ++i) {
      if (decoder_->push(data[i]) != Decoder::Result::kFrame) continue;
      if (decoder_->header().type != doggy::fw::MessageType::kGains) continue;
      std::uint32_t first = 0;
      std::uint8_t count = 0;
      if (doggy::fw::decodeGainsHeader(decoder_->payload(), decoder_->payloadSize(), first, count)) {
        first_samples_.push_back(first);
      }
    }
    core_.write(data, size);
  }
  bool read(std::vector<std::uint8_t>& out, std::chrono::milliseconds timeout) override {
    return core_.read(out, timeout);
  }
  std::string describe() const override { return "recording in-process firmware"; }

 private:
  using Decoder = doggy::fw::FrameDecoder<4096>;
  doggy::experiments::InProcessFirmware core_;
  std::vector<std::uint32_t>& first_samples_;
  std::unique_ptr<Decoder> decoder_;
};

std::vector<std::uint32_t> gainsFirstSamples(int delay_samples, bool compensation, ClosedLoopResult& result) {
  std::vector<std::uint32_t> first_samples;
  ClosedLoopSettings settings = delayed(delay_samples, compensation);
  settings.duration_s = 0.2;
  settings.firmware = FirmwareLoop::kPil;  // the in-process core behind a transport the test can watch
  settings.firmware_transport = [&first_samples] { return std::make_unique<RecordingFirmware>(first_samples); };
  result = runClosedLoop(doggy::test::shippedParameters(), testConfig(), std::nullopt, settings);  // waiting
  return first_samples;
}

TEST(DelayCompensation, SoftwareInTheLoopGetsGainsFromSampleKPlusD) {
  ClosedLoopResult on;
  const std::vector<std::uint32_t> compensated = gainsFirstSamples(3, true, on);
  ClosedLoopResult off;
  const std::vector<std::uint32_t> uncompensated = gainsFirstSamples(3, false, off);
  // The first frame precedes sample 0; then one per camera period k = 0, 5, 10, …
  ASSERT_GE(compensated.size(), 10u);
  ASSERT_EQ(compensated.size(), uncompensated.size());
  for (std::size_t m = 1; m < compensated.size(); ++m) {
    const auto k = static_cast<std::uint32_t>(5 * (m - 1));
    EXPECT_EQ(compensated[m], k + 3) << "frame " << m;
    EXPECT_EQ(uncompensated[m], k + 1) << "frame " << m;
  }
  // Sent from k + 3, the frame's steps are not yet past when it has arrived (2 Mbaud: a GAINS
  // frame takes about three samples on the wire): fewer stale steps than from k + 1.
  ASSERT_TRUE(on.firmware && off.firmware);
  EXPECT_LT(on.firmware->counters.gain_steps_stale, off.firmware->counters.gain_steps_stale);
}

TEST(DelayCompensation, WithTheFirmwareTheDelayMustStayWithinTheUpdatePeriod) {
  ClosedLoopSettings settings = delayed(6, true);
  settings.firmware = FirmwareLoop::kSil;
  EXPECT_THROW(doggy::experiments::validateClosedLoop(doggy::test::shippedParameters(), testConfig(), thesisTask(),
                                                      settings),
               std::invalid_argument);
  settings.delay_compensation = false;
  EXPECT_NO_THROW(doggy::experiments::validateClosedLoop(doggy::test::shippedParameters(), testConfig(),
                                                         thesisTask(), settings));
}

TEST(SolveDeadline, MustFitTheCameraPeriod) {
  ClosedLoopSettings settings = delayed(0, false);
  for (const double bad_s : {0.0, -0.01, 0.021, std::nan("")}) {
    settings.solve_deadline_s = bad_s;
    EXPECT_THROW(doggy::experiments::validateClosedLoop(doggy::test::shippedParameters(), testConfig(),
                                                        thesisTask(), settings),
                 std::invalid_argument)
        << bad_s;
  }
}

TEST(SolveDeadline, ASolveLongerThanThePeriodIsCountedAndWithADeadlineNotUsed) {
  EXPECT_TRUE(doggy::experiments::missesCameraPeriod(0.0201, 0.02));
  EXPECT_FALSE(doggy::experiments::missesCameraPeriod(0.02, 0.02));
  // tloc with 400 fixed iterations instead of the thesis' 4 takes far longer than 20 ms a solve.
  ClosedLoopSettings late = delayed(0, false);
  late.solver_overrides.iterations = 400;
  late.duration_s = 0.04;  // two solves
  // The start of the thesis task's run: its duration is shorter than t_d, so the task is named
  // anew at every sample (runClosedLoopWithTasks), as the ball game does.
  const auto task_at = [](int, const doggy::robot::PlantSample&) {
    return doggy::experiments::SampleTask{thesisTask(), 150};
  };
  const auto ignore = [](int, const doggy::experiments::ClosedLoopSample&) {};
  const ClosedLoopResult counted = doggy::experiments::runClosedLoopWithTasks(
      doggy::test::shippedParameters(), testConfig(), late, task_at, ignore);
  late.solve_deadline_s = 0.02;
  const ClosedLoopResult cut = doggy::experiments::runClosedLoopWithTasks(doggy::test::shippedParameters(),
                                                                          testConfig(), late, task_at, ignore);
  ASSERT_FALSE(counted.solves.empty());
  // Without a deadline: every solve missed the period, and every policy was used (the thesis'
  // simulation); with one, none was: the loop held the pose instead of the zero policy's drift.
  EXPECT_EQ(counted.missed_periods, static_cast<int>(counted.solves.size()));
  EXPECT_GT(counted.solve_time_p50_s, 0.02);
  EXPECT_GE(counted.solve_time_p99_s, counted.solve_time_p50_s);
  for (const auto& solve : counted.solves) EXPECT_TRUE(solve.applied && solve.missed_period);
  EXPECT_EQ(cut.missed_periods, static_cast<int>(cut.solves.size()));
  for (const auto& solve : cut.solves) EXPECT_FALSE(solve.applied);
  EXPECT_GE(cut.hold_pose_entries, 1);
  EXPECT_EQ(cut.samples.back().policy_source, doggy::experiments::PolicySource::kHoldPose);
}

}  // namespace
