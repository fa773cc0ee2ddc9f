#include "sound_reaction.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>

#include "doggy/robot/plant.hpp"
#include "doggy/sound/random_stream.hpp"

namespace doggy::experiments {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kHandHeightMin_m = 1.0, kHandHeightMax_m = 1.7;

struct Turn {
  ClosedLoopResult run;
  robot::RigidModel::State end_state;
  double end_yaw_rad = 0.0;
};

/// The wait problem of a turn to `goal_yaw_rad`: the batting config with q_rest = (goal, 0, 0) and
/// the turn's return weight.
problems::BattingConfig turnConfig(const ReactionModels& models, const ReactionSettings& settings, double goal_yaw_rad) {
  problems::BattingConfig batting = models.batting;
  batting.rest_pose_rad = Eigen::Vector3d(goal_yaw_rad, 0.0, 0.0);
  batting.weights.return_position_per_rad2 = settings.turn_return_position_per_rad2;
  return batting;
}

/// One turn: the "wait" problem (no hit task) with the goal as its rest pose q_rest, from the
/// state the robot is in, by the MPC on the plant — the solver, the guard and the firmware loop
/// of a batting run.
Turn turnTo(const ReactionModels& models, const ReactionSettings& settings, const robot::RigidModel::State& start,
            double goal_yaw_rad) {
  const problems::BattingConfig batting = turnConfig(models, settings, goal_yaw_rad);
  ClosedLoopSettings loop = settings.loop;
  loop.mode = ClosedLoopMode::kMpc;
  loop.duration_s = settings.turn_duration_s;
  loop.initial_state = start;
  Turn turn{runClosedLoop(models.robot, batting, std::nullopt, loop), start, start[0]};
  if (!turn.run.samples.empty()) {
    turn.end_state = robot::toRigidState(turn.run.samples.back().state);
    turn.end_yaw_rad = turn.end_state[0];
  }
  return turn;
}

double clampYaw(const ReactionModels& models, const ReactionSettings& settings, double yaw_rad) {
  return std::clamp(yaw_rad, models.robot.joints.lower_limit_rad[0] + settings.yaw_margin_rad,
                    models.robot.joints.upper_limit_rad[0] - settings.yaw_margin_rad);
}

/// The yaw to turn to from `yaw_rad` for a first estimate: its front candidate (the unwrapped
/// bearing nearest to the yaw), at least min_probe_turn_rad away so the second clap can tell
/// front from back.
double probeGoal(const ReactionModels& models, const ReactionSettings& settings, double yaw_rad, double front_rad) {
  double turn_rad = sound::wrapAngle_rad(front_rad - yaw_rad);
  if (std::abs(turn_rad) < settings.min_probe_turn_rad) {
    turn_rad = std::copysign(settings.min_probe_turn_rad, turn_rad == 0.0 ? 1.0 : turn_rad);
  }
  double goal = clampYaw(models, settings, yaw_rad + turn_rad);
  // Against the joint's end: probe the other way.
  if (std::abs(goal - yaw_rad) < settings.min_probe_turn_rad) goal = clampYaw(models, settings, yaw_rad - turn_rad);
  return goal;
}

/// A bearing in W as the yaw angle of the joint range nearest to `yaw_rad` (the range ±150° is
/// wider than a half turn only by 120°, so at most one of bearing ± 2π lies in it besides).
double yawFor(const ReactionModels& models, const ReactionSettings& settings, double bearing_rad, double yaw_rad) {
  double best = bearing_rad;
  double best_cost = 1e9;
  for (const double candidate : {bearing_rad - 2.0 * kPi, bearing_rad, bearing_rad + 2.0 * kPi}) {
    const double clamped = clampYaw(models, settings, candidate);
    const double cost = std::abs(clamped - candidate) * 10.0 + std::abs(clamped - yaw_rad);
    if (cost < best_cost) {
      best_cost = cost;
      best = clamped;
    }
  }
  return best;
}

std::optional<HeardSound> listen(const sound::MicrophonePair& pair, const ReactionSettings& settings,
                                 const Eigen::Vector3d& person_m, double yaw_rad, std::uint64_t seed) {
  const sound::StereoSignal heard = renderSceneSound(pair, settings.sound, settings.scene, person_m, yaw_rad, seed);
  const std::vector<HeardSound> estimates = listenInBlocks(heard, pair);
  if (estimates.empty()) return std::nullopt;
  return estimates.front();
}

void noteRun(const ClosedLoopResult& run, ReactionTrial& trial) {
  trial.refused_policies += run.refused_policies;
  if (!run.ok() && trial.run_status == "ok") trial.run_status = run.status();
  ++trial.turns;
}

/// The first turn's latency: the clap's arrival → the estimate at the end of its audio block →
/// the next 20 ms MPC solve on the robot's clock (it started with the scene) → that solve's
/// wall-clock time, rounded up to whole samples (the policy reaches the motors at a sample).
void firstTurnLatency(const ReactionSettings& settings, double arrival_s, double available_s,
                      const ClosedLoopResult& run, ReactionTrial& trial) {
  const double sample_s = run.sample_time_s;
  const double update_s = settings.loop.update_period_samples * sample_s;
  trial.detection_delay_s = available_s - arrival_s;
  trial.solve_wait_s = std::ceil(available_s / update_s - 1e-9) * update_s - available_s;
  trial.solve_s = run.solves.empty() ? 0.0 : std::ceil(run.solves.front().solve_time_s / sample_s) * sample_s;
  trial.latency_s = trial.detection_delay_s + trial.solve_wait_s + trial.solve_s;
}

/// The equilibrium's offset from q_rest = (yaw, 0, 0) at rest: −l_x / l_xx of the yaw by the
/// stage cost of the wait problem (the return cost's gradient is zero there, the barrier's not).
double restOffset_rad(const ReactionModels& models, const ReactionSettings& settings, double yaw_rad) {
  const problems::BattingConfig batting = turnConfig(models, settings, yaw_rad);
  const problems::BattingProblem problem(models.robot, batting, std::nullopt);
  const problems::State x = robot::RigidModel::restState(batting.rest_pose_rad, batting.rest_pose_rad);
  problems::CostExpansion expansion;
  problem.stageExpansion(0, x, problems::Input::Zero(), expansion);
  return -expansion.lx[0] / expansion.lxx(0, 0);
}

}  // namespace

double facingLimit_rad(const ReactionModels& models, const ReactionSettings& settings, double offset_rad) {
  constexpr double kStep_rad = kPi / 360.0;
  const double upper = models.robot.joints.upper_limit_rad[0], lower = models.robot.joints.lower_limit_rad[0];
  double limit = 0.0;
  for (double yaw = kStep_rad; yaw < std::min(upper, -lower); yaw += kStep_rad) {
    if (std::abs(restOffset_rad(models, settings, yaw)) > offset_rad ||
        std::abs(restOffset_rad(models, settings, -yaw)) > offset_rad) {
      break;
    }
    limit = yaw;
  }
  return limit;
}

const char* toString(FrontBackAction action) {
  switch (action) {
    case FrontBackAction::kFront: return "front";
    case FrontBackAction::kBehindTurned: return "behind-turned-again";
    case FrontBackAction::kUnresolved: return "unresolved";
    case FrontBackAction::kNotHeard: return "not-heard";
  }
  return "?";
}

ReactionTrial runReactionTrial(const ReactionModels& models, const ReactionSettings& settings, std::uint64_t seed,
                               int index) {
  const auto trial_seed = seed * std::uint64_t{1000003} + static_cast<std::uint64_t>(index);
  sound::RandomStream random(trial_seed);
  // People all round (or within ±people_within_rad), 3–6 m away.
  const double bearing_rad = random.uniform(-settings.people_within_rad, settings.people_within_rad);
  const double range_m = random.uniform(settings.scene.min_range_m, settings.scene.max_range_m);
  const Eigen::Vector3d person_m(range_m * std::cos(bearing_rad), range_m * std::sin(bearing_rad),
                                 random.uniform(kHandHeightMin_m, kHandHeightMax_m));
  ReactionTrial trial = reactToPerson(models, settings, person_m, trial_seed);
  trial.index = index;
  return trial;
}

ReactionTrial reactToPerson(const ReactionModels& models, const ReactionSettings& settings,
                            const Eigen::Vector3d& person_m, std::uint64_t trial_seed) {
  const sound::MicrophonePair pair = sound::microphonePair(*models.robot.microphones);
  const double broadside_rad = pair.broadsideBearing_rad();
  ReactionTrial trial;
  trial.person_bearing_rad = sound::bearingInBase_rad(person_m);
  trial.person_range_m = person_m.head<2>().norm();
  trial.reachable = std::abs(trial.person_bearing_rad) <= settings.facing_limit_rad;
  trial.start_yaw_rad = models.batting.rest_pose_rad[0];
  trial.behind_at_start =
      std::abs(sound::wrapAngle_rad(trial.person_bearing_rad - trial.start_yaw_rad - broadside_rad)) > kPi / 2.0;
  robot::RigidModel::State state = robot::RigidModel::restState(models.batting.rest_pose_rad, models.batting.rest_pose_rad);
  trial.final_yaw_rad = trial.start_yaw_rad;
  const auto finish = [&] {
    trial.error_rad = sound::wrapAngle_rad(trial.final_yaw_rad - trial.person_bearing_rad);
    return trial;
  };
  // The first clap, heard at rest.
  const std::optional<HeardSound> first = listen(pair, settings, person_m, trial.start_yaw_rad, trial_seed);
  if (!first) return finish();
  trial.first_angle_rad = first->estimate.angle_rad;
  const sound::BearingCandidates first_candidates =
      sound::bearingCandidates(trial.first_angle_rad, trial.start_yaw_rad, broadside_rad);
  trial.first_goal_yaw_rad = probeGoal(models, settings, trial.start_yaw_rad, first_candidates.front_rad);
  const Turn first_turn = turnTo(models, settings, state, trial.first_goal_yaw_rad);
  noteRun(first_turn.run, trial);
  firstTurnLatency(settings, directArrival_s(pair, settings.scene, person_m, trial.start_yaw_rad), first->available_s,
                   first_turn.run, trial);
  state = first_turn.end_state;
  trial.second_yaw_rad = first_turn.end_yaw_rad;
  trial.final_yaw_rad = trial.second_yaw_rad;
  trial.final_goal_yaw_rad = trial.first_goal_yaw_rad;
  // The person claps again; the robot listens where the turn ended.
  const std::optional<HeardSound> second = listen(pair, settings, person_m, trial.second_yaw_rad, trial_seed + 7);
  if (!second) return finish();
  trial.second_angle_rad = second->estimate.angle_rad;
  trial.decision = sound::resolveFrontBack(trial.first_angle_rad, trial.start_yaw_rad, trial.second_angle_rad,
                                           trial.second_yaw_rad, broadside_rad, settings.front_back_margin_rad);
  trial.decision_correct = trial.decision.resolved && trial.decision.front_at_first == !trial.behind_at_start;
  const sound::BearingCandidates second_candidates =
      sound::bearingCandidates(trial.second_angle_rad, trial.second_yaw_rad, broadside_rad);
  // The second clap, nearer the broadside for a person in front, is the better measurement.
  const bool use_back = trial.decision.resolved && !trial.decision.front_at_second;
  const double bearing_rad = use_back ? second_candidates.back_rad : second_candidates.front_rad;
  trial.action = !trial.decision.resolved          ? FrontBackAction::kUnresolved
                 : trial.decision.front_at_first ? FrontBackAction::kFront
                                                  : FrontBackAction::kBehindTurned;
  trial.final_goal_yaw_rad = yawFor(models, settings, bearing_rad, trial.second_yaw_rad);
  if (std::abs(trial.final_goal_yaw_rad - trial.second_yaw_rad) > settings.refine_threshold_rad) {
    const Turn second_turn = turnTo(models, settings, state, trial.final_goal_yaw_rad);
    noteRun(second_turn.run, trial);
    trial.final_yaw_rad = second_turn.end_yaw_rad;
  }
  return finish();
}

}  // namespace doggy::experiments
