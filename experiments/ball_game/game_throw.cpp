#include "game_throw.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <set>
#include <limits>
#include <random>
#include <stdexcept>
#include <utility>

#include "doggy/ball/flight.hpp"
#include "doggy/ball/hitting_region.hpp"
#include "doggy/ball/sphere_contact.hpp"
#include "doggy/ball_task/impact.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/tracker.hpp"
#include "doggy/robot/dynamics.hpp"

namespace doggy::experiments {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Without a true first touch, the ball's last chance is this long after the throw's aim time.
constexpr double kPassingMargin_s = 0.2;
// The landing is looked for this long after the contact at most.
constexpr double kMaxLandingSearch_s = 5.0;
// Back at rest: every joint within this of zero, and this slow.
constexpr double kRestAngle_rad = 0.05, kRestRate_rad_per_s = 0.1;
// The plant state's link coordinates (eq. (3.19)): the two bearing angles, then q1..q3.
constexpr Eigen::Index kBearingQ = robot::BearingModel::kQ;
constexpr Eigen::Index kBearingQd = robot::BearingModel::kQd;
constexpr Eigen::Index kLinkQ = robot::BearingModel::kQ + robot::BearingModel::kBearingDof;
constexpr Eigen::Index kLinkQd = robot::BearingModel::kQd + robot::BearingModel::kBearingDof;

/// A decision on its way to the controller.
struct PendingDecision {
  int available_sample = 0;
  int frame_sample = 0;
  ball_task::TrackedTask task;
};

/// The task the controller pursues, in absolute samples.
struct PursuedTask {
  problems::HitTask task;
  int issue_sample = 0;
  int hit_sample = 0;
  Eigen::Vector3d planned_contact_point_m = Eigen::Vector3d::Zero();  ///< on the head's surface
};

/// One throw's game: the ball, perception and the task between the loop's samples.
class ThrowGame {
 public:
  ThrowGame(const GameModels& models, const GameSettings& settings, const ball_task::TaskIssuer& issuer,
            const ball_task::TaskIssuer& update_issuer, const ball::Throw& thrown, std::uint64_t seed,
            const std::optional<ball::ContactSphereCrossing>& true_touch, GameRecorder* recorder)
      : models_(models),
        settings_(settings),
        issuer_(issuer),
        update_issuer_(update_issuer),
        thrown_(thrown),
        true_touch_(true_touch),
        recorder_(recorder),
        kinematics_(models.robot),
        sample_time_s_(models.robot.sample_time_s),
        period_samples_(settings.loop.update_period_samples),
        latency_samples_(std::max(1, static_cast<int>(std::ceil(settings.camera_latency_s / sample_time_s_ - 1e-9)))),
        tracker_(perception::defaultTrackerSettings(models.ball.ball)),
        source_(kinematics_.cameraPoses(0.0, Eigen::Vector2d::Zero()), models.ball.ball, thrown.release,
                thrown.thrower_m, 0.0, modelSettings(models, settings), seed),
        ball_(thrown.release) {
    if (settings.perception == GamePerception::kImages) {
      images_.emplace(models.robot, models.ball, thrown, sceneOf(settings.model.scene), seed);
    }
    std::mt19937_64 random(seed ^ 0x9E3779B97F4A7C15ULL);
    phase_samples_ = std::uniform_int_distribution<int>(0, period_samples_ - 1)(random);
  }

  SampleTask taskAt(int k) {
    while (!pending_.empty() && pending_.front().available_sample <= k) {
      consider(pending_.front());
      pending_.pop_front();
    }
    if (contact_ || !pursued_ || k < pursued_->issue_sample || k >= pursued_->hit_sample) return {};
    return SampleTask{pursued_->task, pursued_->hit_sample};
  }

  void observe(int k, const ClosedLoopSample& sample) {
    const double time_s = sample.time_s;
    if (k > 0) advanceBall(*previous_, sample);
    previous_ = sample;
    if (recorder_ != nullptr) recorder_->sample(k, sample, ball_);
    if (k % period_samples_ == phase_samples_ && !contact_) exposeFrame(k, time_s, sample);
  }

  void finish(ThrowOutcome& outcome) const {
    outcome.frames = frames_;
    outcome.tracked = tracked_;
    outcome.tasks_issued = tasks_issued_;
    outcome.false_tracks = static_cast<int>(false_tracks_.size());
    outcome.tasks_from_clutter = tasks_from_clutter_;
    outcome.perception = images_ ? images_->tally() : model_tally_;
    outcome.touched = contact_.has_value();
    outcome.hit = contact_.has_value() && contact_task_.has_value();
    if (!contact_) return;
    const ball::HittingRegion region = issuer_.region();
    outcome.contact_time_s = contact_->time_s;
    outcome.contact_normal = contact_->normal;
    outcome.contact_radial = (contact_->head_position_m - region.pivot_m).normalized();
    outcome.head_speed_at_contact_mps = contact_->head_velocity_mps.norm();
    const Eigen::Vector3d contact_point = contact_->head_position_m + region.head_radius_m * contact_->normal;
    outcome.contact_offset_m = contact_task_ ? (contact_point - contact_task_->planned_contact_point_m).norm() : kNaN;
    const auto landing =
        ball::descendingCrossing(rebound_, thrown_.return_target_m.z(), models_.ball.ball, kMaxLandingSearch_s);
    outcome.landed = landing.has_value();
    if (landing) {
      outcome.landing_m = landing->state.position_m;
      outcome.landing_error_m = (landing->state.position_m - thrown_.return_target_m).head<2>().norm();
    }
  }

 private:
  static perception::SceneKind sceneOf(perception::SyntheticScene scene) {
    return scene == perception::SyntheticScene::kClutter ? perception::SceneKind::kClutter : perception::SceneKind::kPlain;
  }

  static perception::SyntheticSourceSettings modelSettings(const GameModels& models, const GameSettings& settings) {
    perception::SyntheticSourceSettings s = settings.model;
    s.frame_rate_hz = models.robot.cameras->frame_rate_Hz;
    return s;
  }

  /// The ball over the sample that ends at `now`: the first contact with the head moving on its
  /// sampled path, the impact, and the flight on.
  void advanceBall(const ClosedLoopSample& before, const ClosedLoopSample& now) {
    if (contact_) {
      ball_ = ball::fly(ball_, now.time_s - before.time_s, models_.ball.ball);
      return;
    }
    const ball::HeadPath head{before.time_s, now.time_s, before.head_position_m, before.head_velocity_mps,
                              now.head_position_m, now.head_velocity_mps};
    ball::BallState at_end;
    const std::optional<ball::SphereContact> touch =
        ball::firstContact(ball_, head, models_.ball.impact.head_radius_m, models_.ball.ball, &at_end);
    if (!touch) {
      ball_ = at_end;
      return;
    }
    contact_ = touch;
    contact_task_ = pursued_;
    if (recorder_ != nullptr) recorder_->contact(*touch, contact_task_.has_value());
    const ball_task::ImpactResult impact =
        ball_task::impact(touch->ball.velocity_m_per_s, touch->head_velocity_mps, touch->normal, models_.ball.impact,
                          models_.ball.ball.mass_kg);
    rebound_ = ball::BallState{touch->ball.position_m, impact.rebound_velocity_m_per_s};
    ball_ = ball::fly(rebound_, now.time_s - touch->time_s, models_.ball.ball);
  }

  /// The stereo frame exposed at `time_s`: the candidate model's, or the rendered images' through
  /// the detector (the renderer's ball is the free flight, right until the contact, after which
  /// no frame is exposed).
  perception::StereoFrame perceive(double time_s, const ClosedLoopSample& sample, const perception::StereoPose& poses) {
    if (images_) {
      const perception::RigMotion motion{sample.state[kLinkQ], sample.state.segment<2>(kBearingQ),
                                         sample.state[kLinkQd], sample.state.segment<2>(kBearingQd)};
      return images_->expose(frame_index_++, time_s, motion);
    }
    perception::StereoFrame frame = source_.observe(time_s, ball_, poses);
    ++model_tally_.frames;
    for (const int origin : source_.origins()) model_tally_.false_candidates += origin != perception::kBallOrigin ? 1 : 0;
    return frame;
  }

  void exposeFrame(int k, double time_s, const ClosedLoopSample& sample) {
    const Eigen::Vector2d bearing = sample.state.segment<2>(kBearingQ);
    const perception::StereoPose poses = kinematics_.cameraPoses(sample.state[kLinkQ], bearing);
    const perception::StereoFrame frame = perceive(time_s, sample, poses);
    tracker_.process(frame);
    labelTracks(frame);
    const perception::Track* chosen = tracker_.chosen();
    const Eigen::Vector3d target_m = chosen != nullptr ? chosen->start_position_m : thrown_.return_target_m;
    const ball_task::TaskIssuer& issuer = pursued_ ? update_issuer_ : issuer_;
    ball_task::TrackedTask task = issuer.decide(chosen, !tracker_.tracks().empty(), tracker_.settings(), target_m, true);
    GameFrame record;
    record.time_s = time_s;
    record.decision = task.decision;
    record.time_to_true_impact_s = true_touch_ ? true_touch_->time_s - time_s : kNaN;
    record.hit_point_error_m = true_touch_ && task.prediction
                                   ? (task.prediction->ball.position_m - true_touch_->ball.position_m).norm()
                                   : kNaN;
    frames_.push_back(record);
    if (recorder_ != nullptr) {
      recorder_->frame({k, time_s, &poses, &frame, images_ ? &images_->leftImage() : nullptr,
                        images_ ? &images_->leftDetections() : nullptr, &tracker_, &task});
    }
    if (chosen != nullptr && chosen->status == perception::TrackStatus::kConfirmed) tracked_ = true;
    if (task.decision == ball_task::TaskDecision::kIssued) ++tasks_issued_;
    if (task.decision == ball_task::TaskDecision::kIssued && !onBall(chosen->id)) ++tasks_from_clutter_;
    pending_.push_back({k + latency_samples_, k, std::move(task)});
  }

  /// Which tracks follow the ball: a candidate is the ball's when it lies within 0.1 m of the
  /// true ball or inside its own triangulation covariance's 99.9 % ellipsoid about it (far throws
  /// triangulate decimetres off along the depth); a track is on the ball while at least 80 % of
  /// its candidates were. A confirmed track that is not is a false track (a leaf, a head, a ghost
  /// pairing taken for a ball).
  void labelTracks(const perception::StereoFrame& frame) {
    constexpr double kBallDistance_m = 0.1, kChiSquare3_999 = 16.27, kOnBallShare = 0.8;
    for (const perception::Track& track : tracker_.tracks()) {
      if (track.candidate < 0) continue;
      const perception::StereoCandidate& c = frame.candidates[static_cast<std::size_t>(track.candidate)];
      const Eigen::Vector3d d = c.position_W_m - ball_.position_m;
      const bool ball = d.norm() <= kBallDistance_m || d.dot(c.covariance_m2.ldlt().solve(d)) <= kChiSquare3_999;
      auto& [ball_hits, other] = track_labels_[track.id];
      (ball ? ball_hits : other) += 1;
    }
    for (const perception::Track& track : tracker_.tracks()) {
      const auto& [ball_hits, other] = track_labels_[track.id];
      if (track.status == perception::TrackStatus::kConfirmed && ball_hits < kOnBallShare * (ball_hits + other)) {
        false_tracks_.insert(track.id);
      }
    }
  }
  bool onBall(int id) const {
    const auto it = track_labels_.find(id);
    return it != track_labels_.end() && false_tracks_.count(id) == 0 && it->second.first > 0;
  }

  /// A decision that reached the controller: the newest issued task replaces the pursued one,
  /// unless the pursued one is frozen (its hit within freeze_at_s).
  void consider(const PendingDecision& decision) {
    if (decision.task.decision != ball_task::TaskDecision::kIssued) return;
    const ball_task::HitPlan& plan = *decision.task.plan;
    const int now = decision.available_sample;
    if (pursued_ && settings_.freeze_at_s &&
        static_cast<double>(pursued_->hit_sample - now) * sample_time_s_ <= *settings_.freeze_at_s) {
      return;
    }
    const double frame_time_s = static_cast<double>(decision.frame_sample) * sample_time_s_;
    PursuedTask next;
    next.task = plan.task;
    next.issue_sample = static_cast<int>(std::lround((frame_time_s + plan.issue_time_s) / sample_time_s_));
    next.hit_sample = static_cast<int>(std::lround((frame_time_s + plan.issue_time_s + plan.task.hit_time_s) / sample_time_s_));
    next.planned_contact_point_m = plan.contact->head_centre_m + models_.ball.impact.head_radius_m * plan.contact->normal;
    if (next.hit_sample <= now) return;  // its hit is past already
    pursued_ = next;
  }

  const GameModels& models_;
  const GameSettings& settings_;
  const ball_task::TaskIssuer& issuer_;
  const ball_task::TaskIssuer& update_issuer_;
  const ball::Throw& thrown_;
  const std::optional<ball::ContactSphereCrossing>& true_touch_;
  GameRecorder* recorder_;
  const perception::RigKinematics kinematics_;
  const double sample_time_s_;
  const int period_samples_;
  const int latency_samples_;
  int phase_samples_ = 0;
  perception::Tracker tracker_;
  perception::SyntheticCandidateSource source_;
  std::optional<ImagePerception> images_;  ///< --perception images
  PerceptionTally model_tally_;            ///< the candidate model's (frames, false candidates)
  int frame_index_ = 0;
  ball::BallState ball_;     ///< at the latest observed sample
  ball::BallState rebound_;  ///< just after the contact
  std::optional<ClosedLoopSample> previous_;
  std::optional<ball::SphereContact> contact_;
  std::optional<PursuedTask> pursued_, contact_task_;
  std::deque<PendingDecision> pending_;
  std::vector<GameFrame> frames_;
  bool tracked_ = false;
  int tasks_issued_ = 0;
  int tasks_from_clutter_ = 0;
  std::map<int, std::pair<int, int>> track_labels_;  ///< track id → (ball candidates, others)
  std::set<int> false_tracks_;
};

/// The pose the robot waits in for a throw: facing the thrower (the yaw turned towards the release
/// point, as after the sound reaction of thesis §6.2), pitch and roll zero; kept kRestMargin_rad
/// inside the yaw range.
Eigen::Vector3d restPoseFacing(const Eigen::Vector3d& thrower_m, const robot::RobotParameters& robot) {
  constexpr double kRestMargin_rad = 0.1;
  const double yaw = std::atan2(thrower_m.y(), thrower_m.x());
  const double lower = robot.joints.lower_limit_rad[0] + kRestMargin_rad;
  const double upper = robot.joints.upper_limit_rad[0] - kRestMargin_rad;
  return {std::clamp(yaw, lower, upper), 0.0, 0.0};
}

void scoreRun(const ClosedLoopResult& run, double camera_period_s, double torque_limit_Nm,
              const Eigen::Vector3d& rest_pose_rad, ThrowOutcome& outcome) {
  outcome.solves = static_cast<int>(run.solves.size());
  outcome.failed_solves = run.failed_solves;
  outcome.refused_policies = run.refused_policies;
  for (const ClosedLoopSolve& solve : run.solves) {
    outcome.solve_times_s.push_back(solve.solve_time_s);
    outcome.worst_solve_time_s = std::max(outcome.worst_solve_time_s, solve.solve_time_s);
    outcome.camera_period_misses += missesCameraPeriod(solve.solve_time_s, camera_period_s) ? 1 : 0;
  }
  outcome.joint_limit_excess_rad = run.jointLimitExcess_rad();
  const double max_torque = run.maxAbsTorqueCommand_Nm();
  // A runaway: a joint out of its range, a command that is not finite or far beyond τ_lim (the
  // guard's own bound, 10 τ_lim), or a plant that could not go on.
  outcome.divergence = outcome.joint_limit_excess_rad > 0.0 || !std::isfinite(max_torque) ||
                       max_torque > 10.0 * torque_limit_Nm || run.plantFailed();
  outcome.run_status = run.status();
  if (!run.samples.empty()) {
    const robot::PlantState& x = run.samples.back().state;
    outcome.returned_to_rest = (x.segment<3>(kLinkQ) - rest_pose_rad).cwiseAbs().maxCoeff() < kRestAngle_rad &&
                               x.segment<3>(kLinkQd).cwiseAbs().maxCoeff() < kRestRate_rad_per_s;
  }
}

/// The ball parameters of a replacing task: its lead time may be as short as `min_lead_s`.
ball::BallParameters updateBall(ball::BallParameters ball, double min_lead_s) {
  ball.hitting.lead_time_s.min = std::min(min_lead_s, ball.hitting.lead_time_s.max);
  return ball;
}

}  // namespace

GameThrowRunner::GameThrowRunner(GameModels models, GameSettings settings)
    : models_(std::move(models)),
      settings_(std::move(settings)),
      issuer_(models_.ball, models_.robot, models_.batting, settings_.max_hit_sigma_m),
      update_issuer_(updateBall(models_.ball, settings_.min_update_lead_s), models_.robot, models_.batting,
                     settings_.max_hit_sigma_m),
      truth_planner_(models_.ball, models_.robot, models_.batting) {
  if (!models_.robot.cameras) throw std::invalid_argument("the ball game needs the camera rig (cameras)");
  if (!std::isfinite(settings_.camera_latency_s) || settings_.camera_latency_s < 0.0) {
    throw std::invalid_argument("the camera latency must be finite and non-negative");
  }
  if (settings_.freeze_at_s && !(*settings_.freeze_at_s > 0.0 && std::isfinite(*settings_.freeze_at_s))) {
    throw std::invalid_argument("the freeze time must be positive");
  }
  settings_.loop.mode = ClosedLoopMode::kMpc;
}

ThrowOutcome GameThrowRunner::play(const ball::Throw& thrown, int index, std::uint64_t seed,
                                   GameRecorder* recorder) const {
  const Clock::time_point started = Clock::now();
  ThrowOutcome outcome;
  outcome.index = index;
  outcome.solver = settings_.loop.solver;
  outcome.thrower_m = thrown.thrower_m;
  outcome.target_m = thrown.return_target_m;
  outcome.aimed = thrown.aimed;
  const ball_task::HitPlan true_plan = truth_planner_.plan(thrown.release, thrown.return_target_m);
  outcome.reachable = true_plan.status == ball_task::HitStatus::kHit;
  outcome.true_status = std::string(ball_task::statusName(true_plan.status));
  const std::optional<ball::ContactSphereCrossing> true_touch =
      ball::firstContactSphereCrossing(thrown.release, issuer_.region(), models_.ball.ball);
  const double last_chance_s = true_touch ? true_touch->time_s : thrown.flight_time_s + kPassingMargin_s;
  // The robot waits facing the thrower and returns there after the hit.
  problems::BattingConfig batting = models_.batting;
  batting.rest_pose_rad = restPoseFacing(thrown.thrower_m, models_.robot);
  outcome.rest_yaw_rad = batting.rest_pose_rad[0];
  ClosedLoopSettings loop = settings_.loop;
  loop.duration_s = last_chance_s + settings_.after_s;
  loop.initial_state = robot::RigidModel::restState(batting.rest_pose_rad, batting.rest_pose_rad);
  if (recorder != nullptr) recorder->begin(thrown, index, batting.rest_pose_rad);
  ThrowGame game(models_, settings_, issuer_, update_issuer_, thrown, seed, true_touch, recorder);
  const ClosedLoopResult run = runClosedLoopWithTasks(
      models_.robot, batting, loop, [&game](int k, const robot::PlantSample&) { return game.taskAt(k); },
      [&game](int k, const ClosedLoopSample& sample) { game.observe(k, sample); });
  game.finish(outcome);
  const double camera_period_s = 1.0 / models_.robot.cameras->frame_rate_Hz;
  scoreRun(run, camera_period_s, models_.robot.torqueLimit_Nm(), batting.rest_pose_rad, outcome);
  outcome.wall_time_s = std::chrono::duration<double>(Clock::now() - started).count();
  if (recorder != nullptr) recorder->end(outcome);
  return outcome;
}

}  // namespace doggy::experiments
