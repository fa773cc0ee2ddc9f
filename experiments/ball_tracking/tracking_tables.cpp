#include "tracking_tables.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

#include <fmt/format.h>

#include "doggy/perception/synthetic_candidates.hpp"

namespace doggy::experiments {
namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const Eigen::Vector3d kNaN3 = Eigen::Vector3d::Constant(kNaN);
}  // namespace

std::vector<std::string> tracksColumns() {
  return {"throw", "frame", "time_s", "candidates", "ball_candidates", "tentative", "confirmed", "chosen_id",
          "chosen_on_ball", "score", "x_m", "y_m", "z_m", "vx_m_per_s", "vy_m_per_s", "vz_m_per_s", "drag_coefficient",
          "position_sigma_m", "drag_coefficient_sigma", "true_x_m", "true_y_m", "true_z_m"};
}

std::vector<std::string> predictionColumns() {
  return {"throw", "frame", "time_s", "time_to_impact_s", "decision", "track_id", "predicted_impact_time_s",
          "predicted_impact_x_m", "predicted_impact_y_m", "predicted_impact_z_m", "hit_point_sigma_m",
          "hit_time_sigma_s", "hit_point_error_m", "hit_time_error_s", "planner_status", "issue_in_s", "t_d_s", "p_d_x_m",
          "p_d_y_m", "p_d_z_m", "v_d_x_mps", "v_d_y_mps", "v_d_z_mps", "true_status", "true_t_d_s", "true_p_d_x_m",
          "true_p_d_y_m", "true_p_d_z_m"};
}

void TrackLabels::add(const perception::Tracker& tracker, const std::vector<int>& origins) {
  for (const perception::Track& t : tracker.tracks()) {
    if (t.candidate < 0) continue;
    auto& [ball_hits, other] = counts_[t.id];
    (origins[static_cast<std::size_t>(t.candidate)] == perception::kBallOrigin ? ball_hits : other) += 1;
  }
}

bool TrackLabels::onBall(int id) const {
  const auto it = counts_.find(id);
  if (it == counts_.end()) return false;
  const auto [ball_hits, other] = it->second;
  return ball_hits >= kOnBallShare * (ball_hits + other);
}

void writeTrackRow(CsvWriter& csv, int throw_index, const perception::StereoFrame& frame,
                   const perception::TrackerFrameStats& stats, const perception::Track* chosen,
                   const FrameTruthView& truth) {
  csv.add(static_cast<std::int64_t>(throw_index)).add(static_cast<std::int64_t>(frame.index)).add(frame.time_s);
  csv.add(static_cast<std::int64_t>(stats.candidates));
  if (truth.origins != nullptr) {
    csv.add(static_cast<std::int64_t>(std::count(truth.origins->begin(), truth.origins->end(), perception::kBallOrigin)));
  } else {
    csv.add(kNaN);
  }
  csv.add(static_cast<std::int64_t>(stats.tentative)).add(static_cast<std::int64_t>(stats.confirmed));
  csv.add(static_cast<std::int64_t>(chosen != nullptr ? chosen->id : -1));
  const bool judged = chosen != nullptr && truth.labels != nullptr;
  csv.add(static_cast<std::int64_t>(judged ? (truth.labels->onBall(chosen->id) ? 1 : 0) : -1));
  csv.add(chosen != nullptr ? chosen->score : kNaN);
  if (chosen != nullptr) {
    const perception::BallEstimate& e = chosen->estimate;
    csv.add(Eigen::Vector3d(e.mean.head<3>())).add(Eigen::Vector3d(e.mean.segment<3>(3))).add(e.mean(6));
    csv.add(std::sqrt(e.covariance.topLeftCorner<3, 3>().trace())).add(std::sqrt(e.covariance(6, 6)));
  } else {
    csv.add(kNaN3).add(kNaN3).add(kNaN).add(kNaN).add(kNaN);
  }
  csv.add(truth.ball != nullptr ? truth.ball->position_m : kNaN3);
  csv.endRow();
}

void writePredictionRow(CsvWriter& csv, int throw_index, const perception::StereoFrame& frame,
                        const ball_task::TrackedTask& task, const perception::Track* chosen,
                        const FrameTruthView& truth) {
  const ball::ContactSphereCrossing* touch =
      truth.impact != nullptr && truth.impact->first_touch ? &*truth.impact->first_touch : nullptr;
  const auto& p = task.prediction;
  csv.add(static_cast<std::int64_t>(throw_index)).add(static_cast<std::int64_t>(frame.index)).add(frame.time_s);
  csv.add(touch != nullptr ? touch->time_s - frame.time_s : kNaN);
  csv.addText(ball_task::decisionName(task.decision));
  csv.add(static_cast<std::int64_t>(chosen != nullptr ? chosen->id : -1));
  csv.add(p ? p->time_s : kNaN).add(p ? p->ball.position_m : kNaN3);
  csv.add(p ? p->pointSigma_m() : kNaN).add(p ? p->time_sigma_s : kNaN);
  csv.add(p && touch != nullptr ? (p->ball.position_m - touch->ball.position_m).norm() : kNaN);
  csv.add(p && touch != nullptr ? p->time_s - touch->time_s : kNaN);
  const bool planned = task.plan.has_value() && task.plan->contact.has_value();
  csv.addText(task.plan ? ball_task::statusName(task.plan->status) : "-");
  csv.add(planned ? task.plan->issue_time_s : kNaN).add(planned ? task.plan->task.hit_time_s : kNaN);
  csv.add(planned ? task.plan->task.position_m : kNaN3);
  csv.add(planned && task.plan->choice ? task.plan->task.velocity_mps : kNaN3);
  if (truth.impact != nullptr) {
    const ball_task::HitPlan& true_plan = truth.impact->plan;
    const bool true_planned = true_plan.contact.has_value();
    csv.addText(ball_task::statusName(true_plan.status));
    csv.add(true_planned ? true_plan.contact->time_s - frame.time_s : kNaN);
    csv.add(true_planned ? true_plan.task.position_m : kNaN3);
  } else {
    csv.addText("-").add(kNaN).add(kNaN3);
  }
  csv.endRow();
}

std::string overlayCaption(const perception::StereoFrame& frame, const ball_task::TrackedTask& task) {
  std::string caption = fmt::format("frame {}  t={:.2f} s  {}", frame.index, frame.time_s, ball_task::decisionName(task.decision));
  if (task.prediction) caption += fmt::format("  impact in {:.0f} ms", 1e3 * (task.prediction->time_s - frame.time_s));
  return caption;
}

}  // namespace doggy::experiments
