#pragma once
// A stereo recording (experiments/inputs/recorded_images.hpp) tracked frame by frame:
// `doggy track --left A --right B`. The cameras are those of the parameter file's rig with the
// robot still at `yaw_rad` and the bearing at rest (the detector needs still cameras); frame k is
// at k / frame rate s. There is no truth: the tables' truth columns are NaN, and the figures
// are what the tracker and the task issuer made of the frames.

#include <map>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "doggy/perception/hit_prediction.hpp"
#include "overlay_video.hpp"
#include "plot.hpp"
#include "recorded_images.hpp"
#include "throw_tracking.hpp"

namespace doggy::experiments {

struct RecordingFigures {
  int frames = 0;
  int frames_with_candidates = 0;
  int candidates = 0;
  int confirmed_tracks = 0;   ///< distinct tracks that were confirmed
  int first_chosen_frame = -1;
  int tasks_issued = 0;
  std::map<std::string, int> decisions;
  double detection_time_s = 0.0, tracker_time_s = 0.0;
  /// The last frame's prediction with its frame time, when a track was chosen then or before.
  std::optional<perception::HitPrediction> last_prediction;
  double last_prediction_frame_time_s = 0.0;
};

/// Tracks every pair of `recording` into `sinks` (the overlay, when given, gets every frame);
/// the predictions are also plotted into `plot` (one row per frame with a prediction). Throws
/// RecordingError when a frame cannot be read.
RecordingFigures trackRecording(StereoRecording& recording, const TrackingModels& models, double yaw_rad,
                                bool plan_every_frame, TrackingSinks& sinks, PlotData& plot);

/// Adds summary.json's figures of a recording to `summary` (docs/perception.md lists them).
void addRecordingFigures(nlohmann::ordered_json& summary, const RecordingFigures& figures);

/// predictions.png of a recording: the predicted time to impact and hit point against the frame time.
PlotData recordingPredictionData();
PngPlot recordingPredictionPlot(const std::string& title);

}  // namespace doggy::experiments
