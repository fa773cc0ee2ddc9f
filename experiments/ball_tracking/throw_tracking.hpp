#pragma once
// Throws from the throw generator tracked end to end, scored against their truth: the core of
// `doggy track --throws N` (docs/perception.md, "doggy track"). Per throw the frames come from the
// synthetic candidate source (robot/perception/synthetic_candidates.hpp) or, with
// image_detections, from the rendered stereo images through the image detector
// (scene_renderer.hpp, detection.hpp); the tracker follows them, the task issuer decides at every
// frame, and the figures collect the errors 300 ms before the true impact. A no-drag pass (c_d
// pinned at 0) over the same frames is the ablation.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/ball_task/tracked_task.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"
#include "overlay_video.hpp"
#include "plot.hpp"
#include "tracking_tables.hpp"

namespace doggy::experiments {

/// The errors are those of the prediction made this long before the true impact.
inline constexpr double kLeadForErrors_s = 0.3;

/// The models every tracking run shares.
struct TrackingModels {
  robot::RobotParameters robot;  ///< with a camera rig
  ball::BallParameters ball;
  problems::BattingConfig batting;
  double max_hit_sigma_m = ball_task::kDefaultMaxHitSigma_m;
};

struct ThrowTrackingSettings {
  std::uint64_t seed = 1;
  bool clutter = false;
  /// Render every throw and run the image detector, instead of the synthetic candidate source.
  bool image_detections = false;
  double sigma_px = 0.3;    ///< the synthetic source's centroid noise per image coordinate
  double occlusion = 0.05;  ///< the synthetic source's per-image miss probability
  bool plan_every_frame = true;
};

/// Where a run's frames go: the two tables, and the overlay video when there is one (it needs
/// images: image_detections).
struct TrackingSinks {
  CsvWriter& tracks;
  CsvWriter& predictions;
  OverlayVideo* video = nullptr;
};

/// The figures of a whole run, and the errors per time before impact for the plot.
struct TrackingFigures {
  int throws = 0, throws_with_impact = 0, tracked = 0, false_tracks = 0, frames = 0, tasks_issued = 0;
  double tracking_time_s = 0.0, planning_time_s = 0.0;
  int planned_frames = 0;
  std::vector<double> triangulation_errors_m, point_errors_m, time_errors_s, nodrag_point_errors_m,
      nodrag_time_errors_s, drag_estimates;
  std::map<int, std::vector<double>> binned, nodrag_binned;  ///< 20 ms bin of time before impact → point errors
  std::map<std::string, int> decisions;
};

class ThrowTracking {
 public:
  /// Throws std::invalid_argument when the batting config's horizon does not fit the planner.
  ThrowTracking(TrackingModels models, ThrowTrackingSettings settings);
  /// One throw (`index` in the run: its row label and its scene's seed), into `sinks` and `figures`.
  void track(const ball::Throw& thrown, int index, TrackingSinks& sinks, TrackingFigures& figures) const;

 private:
  TrackingModels models_;
  ThrowTrackingSettings settings_;
  ball_task::TaskIssuer issuer_;
  ball_task::HitPlanner truth_planner_;
};

/// Adds summary.json's figures of a run to `summary`: tracked_rate … decisions (docs/perception.md lists them).
void addTrackingFigures(nlohmann::ordered_json& summary, const TrackingFigures& figures);

/// prediction_error.png: median and p95 hit point error against the time before impact, with c_d
/// estimated and without drag.
PlotData predictionErrorData(const TrackingFigures& figures);
PngPlot predictionErrorPlot(const std::string& title);

}  // namespace doggy::experiments
