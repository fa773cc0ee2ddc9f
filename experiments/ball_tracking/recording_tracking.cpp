#include "recording_tracking.hpp"

#include <chrono>
#include <limits>
#include <set>

#include <fmt/format.h>

#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/detection.hpp"
#include "doggy/perception/tracker.hpp"

namespace doggy::experiments {
namespace {
using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

PlotData recordingPredictionData() {
  return PlotData({"time_s", "time_to_impact_s", "impact_x_m", "impact_y_m", "impact_z_m"});
}

RecordingFigures trackRecording(StereoRecording& recording, const TrackingModels& models, double yaw_rad,
                                bool plan_every_frame, TrackingSinks& sinks, PlotData& plot) {
  const perception::StereoPose poses = perception::RigKinematics(models.robot).cameraPoses(yaw_rad, Eigen::Vector2d::Zero());
  perception::Detector detector(models.robot, models.ball);
  perception::Tracker tracker(perception::defaultTrackerSettings(models.ball.ball));
  const ball_task::TaskIssuer issuer(models.ball, models.robot, models.batting, models.max_hit_sigma_m);
  OverlayPainter painter(poses.left, models.ball.ball);
  RecordingFigures figures;
  std::set<int> confirmed;
  cv::Mat left, right;
  for (int index = 0; recording.read(left, right); ++index) {
    const double time_s = index / recording.frameRate_Hz();
    Clock::time_point started = Clock::now();
    const perception::StereoFrame frame = detector.detect(left, right, poses, index, time_s);
    figures.detection_time_s += secondsSince(started);
    started = Clock::now();
    const perception::TrackerFrameStats stats = tracker.process(frame);
    figures.tracker_time_s += secondsSince(started);
    const perception::Track* chosen = tracker.chosen();
    for (const perception::Track& t : tracker.tracks()) {
      if (t.status == perception::TrackStatus::kConfirmed) confirmed.insert(t.id);
    }
    // Without a truth the return target is where the chosen track started: the thrower's hand.
    const Eigen::Vector3d target_m = chosen != nullptr ? chosen->start_position_m : Eigen::Vector3d::Zero();
    const ball_task::TrackedTask task =
        issuer.decide(chosen, !tracker.tracks().empty(), tracker.settings(), target_m, plan_every_frame);
    ++figures.frames;
    figures.frames_with_candidates += frame.candidates.empty() ? 0 : 1;
    figures.candidates += static_cast<int>(frame.candidates.size());
    if (chosen != nullptr && figures.first_chosen_frame < 0) figures.first_chosen_frame = index;
    ++figures.decisions[std::string(ball_task::decisionName(task.decision))];
    figures.tasks_issued += task.decision == ball_task::TaskDecision::kIssued ? 1 : 0;
    if (task.prediction) {
      figures.last_prediction = task.prediction;
      figures.last_prediction_frame_time_s = time_s;
      const Eigen::Vector3d& p = task.prediction->ball.position_m;
      plot.addRow({time_s, task.prediction->time_s - time_s, p.x(), p.y(), p.z()});
    }
    writeTrackRow(sinks.tracks, 0, frame, stats, chosen, {});
    writePredictionRow(sinks.predictions, 0, frame, task, chosen, {});
    if (sinks.video != nullptr) {
      painter.draw(left, {&frame, &detector.lastLeft(), &tracker, &task, overlayCaption(frame, task)});
      sinks.video->write(left);
    }
  }
  figures.confirmed_tracks = static_cast<int>(confirmed.size());
  return figures;
}

void addRecordingFigures(nlohmann::ordered_json& json, const RecordingFigures& f) {
  json["frames"] = f.frames;
  json["frames_with_candidates"] = f.frames_with_candidates;
  json["candidates_per_frame"] = f.frames > 0 ? static_cast<double>(f.candidates) / f.frames : kNaN;
  json["confirmed_tracks"] = f.confirmed_tracks;
  json["first_chosen_frame"] = f.first_chosen_frame;
  json["tasks_issued"] = f.tasks_issued;
  json["decisions"] = f.decisions;
  if (f.last_prediction) {
    const Eigen::Vector3d& p = f.last_prediction->ball.position_m;
    json["last_prediction"] = {{"frame_time_s", f.last_prediction_frame_time_s},
                               {"impact_time_s", f.last_prediction->time_s},
                               {"impact_m", {p.x(), p.y(), p.z()}},
                               {"hit_point_sigma_m", f.last_prediction->pointSigma_m()},
                               {"hit_time_sigma_s", f.last_prediction->time_sigma_s}};
  } else {
    json["last_prediction"] = nullptr;
  }
  const double busy_s = f.detection_time_s + f.tracker_time_s;
  json["frames_per_s"] = busy_s > 0.0 ? f.frames / busy_s : kNaN;
}

PngPlot recordingPredictionPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "predictions";
  plot.width_px = 1100;
  plot.height_px = 650;
  plot.commands = fmt::format(
      "# The chosen track's predicted first touch of the hitting region at every frame of the\n"
      "# recording: the time to impact (left axis) and the hit point's coordinates (right axis).\n"
      "set title {} noenhanced\nset xlabel 'frame time (s)'\nset ylabel 'predicted time to impact (s)'\n"
      "set y2label 'predicted hit point (m)'\nset y2tics\nset ytics nomirror\nset grid\nset key top right\n"
      "plot data_file using 1:2 with linespoints lw 2 title 'time to impact', \\\n"
      "     data_file using 1:3 axes x1y2 with lines lw 1 title 'x', \\\n"
      "     data_file using 1:4 axes x1y2 with lines lw 1 title 'y', \\\n"
      "     data_file using 1:5 axes x1y2 with lines lw 1 title 'z'\n",
      gnuplotString(title));
  return plot;
}

}  // namespace doggy::experiments
