// The batting task from the tracker (tracked_task.hpp).

#include "doggy/ball_task/tracked_task.hpp"

#include <fmt/format.h>

namespace doggy::ball_task {

std::string_view decisionName(TaskDecision decision) {
  switch (decision) {
    case TaskDecision::kIssued: return "issued";
    case TaskDecision::kNoTrack: return "no_track";
    case TaskDecision::kNotConfirmed: return "not_confirmed";
    case TaskDecision::kNoHitPredicted: return "no_hit_predicted";
    case TaskDecision::kUncertain: return "uncertain";
    case TaskDecision::kNotPlanned: return "not_planned";
    case TaskDecision::kPlannerRefused: return "planner_refused";
  }
  return "unknown";
}

TaskIssuer::TaskIssuer(const ball::BallParameters& ball, const robot::RobotParameters& robot,
                       const problems::BattingConfig& batting, double max_hit_sigma_m)
    : ball_(ball), robot_(robot), batting_(batting), region_(ball::makeHittingRegion(robot, ball)),
      max_hit_sigma_m_(max_hit_sigma_m) {}

TrackedTask TaskIssuer::decide(const perception::Track* track, bool any_tentative,
                               const perception::TrackerSettings& settings, const Eigen::Vector3d& target_m,
                               bool plan) const {
  TrackedTask result;
  if (track == nullptr) {
    result.decision = any_tentative ? TaskDecision::kNotConfirmed : TaskDecision::kNoTrack;
    result.reason = any_tentative ? "no track is confirmed yet" : "no track";
    return result;
  }
  if (track->status != perception::TrackStatus::kConfirmed) {
    result.decision = TaskDecision::kNotConfirmed;
    result.reason = fmt::format("track {} is not confirmed", track->id);
    return result;
  }
  result.prediction =
      perception::predictFirstTouch(track->estimate, region_, settings.ball, settings.noise, settings.drag_estimated);
  if (!result.prediction) {
    result.decision = TaskDecision::kNoHitPredicted;
    result.reason = "the predicted flight never touches the contact sphere";
    return result;
  }
  if (result.prediction->pointSigma_m() > max_hit_sigma_m_) {
    result.decision = TaskDecision::kUncertain;
    result.reason = fmt::format("the predicted hit point's uncertainty {:.3f} m is above {:.3f} m",
                                result.prediction->pointSigma_m(), max_hit_sigma_m_);
    return result;
  }
  if (!plan) {
    result.decision = TaskDecision::kNotPlanned;
    return result;
  }
  // The planner's clock starts at this frame: the task may be issued now (tracking time 0), with
  // the flight of the track's own c_d.
  ball::BallParameters now = ball_;
  now.hitting.tracking_time_s = 0.0;
  now.ball = perception::withDrag(settings.ball, track->estimate.dragCoefficient());
  const HitPlanner planner(now, robot_, batting_);
  result.plan = planner.plan(track->estimate.state(), target_m);
  result.decision = result.plan->status == HitStatus::kHit ? TaskDecision::kIssued : TaskDecision::kPlannerRefused;
  result.reason = result.plan->reason;
  return result;
}

}  // namespace doggy::ball_task
