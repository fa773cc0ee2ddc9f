#pragma once
// The sound reaction in closed loop (thesis §6.2: after a sound is detected the yaw joint turns
// toward it). A person at a random bearing claps; the robot at rest localises the clap with its
// two microphones, which cannot tell front from back, turns toward the front candidate, listens
// to the person's next clap, decides front or back (sound::resolveFrontBack) and, if the person
// was behind, turns again. Every turn is a yaw goal for the existing controller: the batting
// problem with no hit task ("wait") whose rest pose q_rest (problems::BattingConfig::rest_pose_rad)
// is the goal yaw, solved by the MPC of closed_loop (runClosedLoop: the solver, the policy guard,
// the firmware loop and the plant), exactly the path a batting task takes. docs/sound.md.

#include <cstdint>
#include <string>

#include "closed_loop.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"
#include "sound_listening.hpp"

namespace doggy::experiments {

struct ReactionSettings {
  SceneTrialSettings scene{20.0, 0.3};
  SceneSound sound;
  ClosedLoopSettings loop;  ///< mode kMpc; the solver and the firmware loop of the turns
  double turn_duration_s = 2.0;  ///< each turn's closed-loop run, s (the robot is at rest after it)
  /// A turn's return weight w_pr on ‖q − q_goal‖², 1/rad² (the batting config's is 100): stiff
  /// enough that the joint-limit barrier, which pulls the resting robot back from the ends of the
  /// yaw range, moves the rest only a little (with the batting config's it rests well short of
  /// goals near the ends: docs/sound.md, "The facing limit").
  double turn_return_position_per_rad2 = 1.0e4;
  /// A first estimate this close to straight ahead (or straight behind) would turn too little to
  /// tell front from back: the robot turns at least this far (toward the front candidate's side).
  double min_probe_turn_rad = 0.5236;
  /// Goals stay this far inside the yaw joint's range; the people stand within it.
  double yaw_margin_rad = 0.1745;
  /// A second turn only when the refined goal is this far from where the robot is.
  double refine_threshold_rad = 0.035;
  double front_back_margin_rad = 0.17;  ///< resolveFrontBack's: the rival pairing must disagree more
  /// ±facingLimit_rad(models): the people within it count as reachable.
  double facing_limit_rad = 1.8;
  /// The people's bearings are uniform in ±this in the base frame (π: all round, the default;
  /// a stand in front of the robot, as on the Open Campus day, is a smaller one).
  double people_within_rad = 3.141592653589793;
};

/// How the robot decided front or back in one trial.
enum class FrontBackAction {
  kFront,          ///< the person was in front of the first measurement: one turn (and a refinement)
  kBehindTurned,   ///< behind: the second measurement said so and the robot turned again
  kUnresolved,     ///< the two measurements did not decide (the front candidate kept)
  kNotHeard,       ///< a clap was not detected
};
const char* toString(FrontBackAction action);

struct ReactionTrial {
  int index = 0;
  double person_bearing_rad = 0.0;  ///< in the base frame, from the yaw axis
  double person_range_m = 0.0;
  bool reachable = true;            ///< within ±facingLimit_rad: the robot can face the person
  double start_yaw_rad = 0.0;
  bool behind_at_start = false;     ///< the truth: behind the broadside at the first clap
  double first_angle_rad = 0.0;     ///< eq. (6.1) of the first clap
  double first_goal_yaw_rad = 0.0;
  double second_angle_rad = 0.0;
  double second_yaw_rad = 0.0;      ///< where the first turn ended (the second clap heard there)
  sound::FrontBackDecision decision;
  FrontBackAction action = FrontBackAction::kNotHeard;
  bool decision_correct = false;    ///< resolved, and front/back as the truth
  double final_goal_yaw_rad = 0.0;
  double final_yaw_rad = 0.0;
  double error_rad = 0.0;           ///< final yaw − person bearing, wrapped
  int turns = 0;
  // The latency of the first turn: the clap's arrival at the nearer microphone to the first
  // policy of the turn reaching the motors.
  double detection_delay_s = 0.0;   ///< arrival → the end of the audio block that gave the estimate
  double solve_wait_s = 0.0;        ///< → the next MPC solve (every N_up samples, 20 ms)
  double solve_s = 0.0;             ///< the first solve's wall-clock time, rounded up to samples
  double latency_s = 0.0;
  std::string run_status = "ok";    ///< the worst closed-loop status of the turns
  int refused_policies = 0;
};

/// The models a reaction runs on: the robot (with its microphones) and the batting config whose
/// rest pose becomes each turn's goal.
struct ReactionModels {
  robot::RobotParameters robot;
  problems::BattingConfig batting;
};

/// The largest yaw the controller can face: where the wait problem's joint-limit barrier, pulling
/// against the return cost toward q_rest, moves the equilibrium less than `offset_rad` (by one
/// Newton step on the problem's own stage cost at rest). The barrier of batting.yaml holds the yaw
/// back near its ±150° ends, so beyond this the robot stops short of a goal.
double facingLimit_rad(const ReactionModels& models, const ReactionSettings& settings, double offset_rad = 0.035);

/// One person at `person_m` (base frame W) clapping twice, the robot starting at rest in the
/// batting config's rest pose; `seed` names the claps and the noise.
ReactionTrial reactToPerson(const ReactionModels& models, const ReactionSettings& settings,
                            const Eigen::Vector3d& person_m, std::uint64_t seed);

/// Trial `index` of `seed`, a person anywhere all round: the same numbers on every platform but the solve times.
ReactionTrial runReactionTrial(const ReactionModels& models, const ReactionSettings& settings, std::uint64_t seed,
                               int index);

}  // namespace doggy::experiments
