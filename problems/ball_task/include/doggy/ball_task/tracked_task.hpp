#pragma once
// The batting task from the tracker (robot/perception/tracker.hpp), re-issued at every camera
// frame as the prediction improves: the chosen track's first touch of the contact sphere with its
// uncertainty (hit_prediction.hpp), and the HitPlanner's task from the track's state now, with the
// track's c_d. A task is issued only from a track the tracker trusts: confirmed, with the
// predicted hit point's uncertainty (√trace of its covariance) within max_hit_sigma_m. An
// unreachable or unplannable throw is the planner's status, never a forced task.

#include <optional>
#include <string>
#include <string_view>

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball_task/ball_task.hpp"
#include "doggy/perception/hit_prediction.hpp"
#include "doggy/perception/tracker.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::ball_task {

/// What one frame's decision is.
enum class TaskDecision {
  kIssued,          ///< the planner's task (status hit) from a trusted track
  kNoTrack,         ///< no track at all
  kNotConfirmed,    ///< only tentative tracks: nothing is trusted yet
  kNoHitPredicted,  ///< the chosen track's flight never touches the contact sphere
  kUncertain,       ///< the predicted hit point's uncertainty is above the bound
  kNotPlanned,      ///< trusted, but planning was not asked for
  kPlannerRefused,  ///< trusted; the planner's status (plan.status) says why there is no task
};

/// issued, no_track, not_confirmed, no_hit_predicted, uncertain, not_planned, planner_refused.
std::string_view decisionName(TaskDecision decision);

/// The default bound on the predicted hit point's uncertainty (1σ RMS radius): a tenth of the
/// head radius, below which the head's 0.2 m sphere meets the ball anyway (docs/perception.md).
inline constexpr double kDefaultMaxHitSigma_m = 0.02;

struct TrackedTask {
  TaskDecision decision = TaskDecision::kNoTrack;
  std::optional<perception::HitPrediction> prediction;  ///< of the chosen track, trusted or not
  std::optional<HitPlan> plan;  ///< times after the frame: plan.contact->time_s, issue_time_s, task.hit_time_s
  std::string reason;           ///< one line; empty for an issued task
};

class TaskIssuer {
 public:
  TaskIssuer(const ball::BallParameters& ball, const robot::RobotParameters& robot,
             const problems::BattingConfig& batting, double max_hit_sigma_m = kDefaultMaxHitSigma_m);

  /// The decision for `track` (the tracker's chosen track, or nullptr; `any_tentative` tells
  /// "nothing seen" from "not confirmed yet"). Plans only when `plan` is set.
  TrackedTask decide(const perception::Track* track, bool any_tentative, const perception::TrackerSettings& settings,
                     const Eigen::Vector3d& target_m, bool plan) const;

  const ball::HittingRegion& region() const { return region_; }
  double maxHitSigma_m() const { return max_hit_sigma_m_; }

 private:
  ball::BallParameters ball_;
  robot::RobotParameters robot_;
  problems::BattingConfig batting_;
  ball::HittingRegion region_;
  double max_hit_sigma_m_ = 0.0;
};

}  // namespace doggy::ball_task
