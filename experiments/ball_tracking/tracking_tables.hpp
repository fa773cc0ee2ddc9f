#pragma once
// The two per-frame tables of `doggy track` (docs/perception.md, "doggy track", has the columns):
// tracks.csv (what the tracker holds and the chosen track's state) and predictions.csv (the
// predicted first touch of the hitting region, the task decision and, when the truth is known,
// the errors). One source of truth for their columns: the writers below and the column lists
// are side by side. Without a truth (recordings) its columns are NaN and chosen_on_ball is −1.

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "csv_writer.hpp"
#include "doggy/ball/flight.hpp"
#include "doggy/ball/hitting_region.hpp"
#include "doggy/ball_task/ball_task.hpp"
#include "doggy/ball_task/tracked_task.hpp"
#include "doggy/perception/stereo_frame.hpp"
#include "doggy/perception/tracker.hpp"

namespace doggy::experiments {

std::vector<std::string> tracksColumns();
std::vector<std::string> predictionColumns();

/// Which object each track's candidates came from (synthetic source or rendered truth).
class TrackLabels {
 public:
  /// A track is on the ball when at least this share of its candidates came from the ball.
  static constexpr double kOnBallShare = 0.8;
  /// Adds the latest frame's assignments; origins[c] is kBallOrigin for the ball's candidates.
  void add(const perception::Tracker& tracker, const std::vector<int>& origins);
  bool onBall(int id) const;

 private:
  std::map<int, std::pair<int, int>> counts_;  ///< id → (ball, other)
};

/// The truth of one throw's impact: the first touch of the hitting region by the true flight and
/// the planner's answer on the true flight.
struct TruthImpact {
  std::optional<ball::ContactSphereCrossing> first_touch;
  ball_task::HitPlan plan;
};

/// What the truth says about one frame, when there is one.
struct FrameTruthView {
  const std::vector<int>* origins = nullptr;   ///< per candidate
  const TrackLabels* labels = nullptr;
  const ball::BallState* ball = nullptr;       ///< the ball at the frame
  const TruthImpact* impact = nullptr;
};

void writeTrackRow(CsvWriter& csv, int throw_index, const perception::StereoFrame& frame,
                   const perception::TrackerFrameStats& stats, const perception::Track* chosen,
                   const FrameTruthView& truth);

void writePredictionRow(CsvWriter& csv, int throw_index, const perception::StereoFrame& frame,
                        const ball_task::TrackedTask& task, const perception::Track* chosen,
                        const FrameTruthView& truth);

/// The overlay's caption for a frame: "frame N  t=…  decision  impact in … ms".
std::string overlayCaption(const perception::StereoFrame& frame, const ball_task::TrackedTask& task);

}  // namespace doggy::experiments
