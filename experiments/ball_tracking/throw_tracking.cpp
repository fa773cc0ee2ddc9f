#include "throw_tracking.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <set>
#include <utility>

#include <fmt/format.h>

#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/detection.hpp"
#include "doggy/perception/scene_renderer.hpp"
#include "doggy/perception/synthetic_candidates.hpp"
#include "json_summary.hpp"

namespace doggy::experiments {
namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The triangulation figure: ball candidates at 3 m ± this from the left camera.
constexpr double kTriangulationRange_m = 3.0, kTriangulationBand_m = 0.25;
// Without an impact the frames run this long after the release.
constexpr double kNoImpactDuration_s = 1.2;
// The prediction-error plot's bins of time before impact.
constexpr double kPlotBin_s = 0.02, kPlotSpan_s = 0.7;

/// One frame of a throw with its truth; the images only from the rendered source.
struct SourcedFrame {
  perception::StereoFrame frame;
  std::vector<int> origins;
  ball::BallState truth;
  cv::Mat left_image;
  std::vector<perception::ImageDetection> left_detections;
};

/// A throw's frames, one at a time; timed() is the source's own time (the detector's alone for
/// rendered images: rendering the scene is not the robot's work).
class ThrowFrameSource {
 public:
  virtual ~ThrowFrameSource() = default;
  virtual bool next(SourcedFrame& out) = 0;
  double timed_s() const { return timed_s_; }

 protected:
  double timed_s_ = 0.0;
};

class SyntheticThrowSource final : public ThrowFrameSource {
 public:
  SyntheticThrowSource(const TrackingModels& models, const ThrowTrackingSettings& settings, const ball::Throw& thrown,
                       const perception::StereoPose& poses, double end_s, std::uint64_t seed)
      : source_(poses, models.ball.ball, thrown.release, thrown.thrower_m, end_s, sourceSettings(models, settings), seed) {}

  bool next(SourcedFrame& out) override {
    const Clock::time_point started = Clock::now();
    std::optional<perception::StereoFrame> frame = source_.next();
    timed_s_ += secondsSince(started);
    if (!frame) return false;
    out.frame = std::move(*frame);
    out.origins = source_.origins();
    out.truth = source_.truth();
    return true;
  }

 private:
  static perception::SyntheticSourceSettings sourceSettings(const TrackingModels& models,
                                                            const ThrowTrackingSettings& settings) {
    perception::SyntheticSourceSettings s;
    s.scene = settings.clutter ? perception::SyntheticScene::kClutter : perception::SyntheticScene::kPlain;
    s.centroid_sigma_px = settings.sigma_px;
    s.occlusion_probability = settings.occlusion;
    s.frame_rate_hz = models.robot.cameras->frame_rate_Hz;
    return s;
  }
  perception::SyntheticCandidateSource source_;
};

/// The whole image pipeline: each frame rendered, then the image detector and stereo matcher. A
/// candidate is the ball's when the renderer's truth says so (candidateIsBall).
class RenderedThrowSource final : public ThrowFrameSource {
 public:
  RenderedThrowSource(const TrackingModels& models, const ThrowTrackingSettings& settings, const ball::Throw& thrown,
                      double yaw_rad, double end_s, std::uint64_t seed)
      : renderer_(models.robot, models.ball, thrown.release, thrown.flight_time_s,
                  settings.clutter ? perception::SceneKind::kClutter : perception::SceneKind::kPlain, seed),
        detector_(models.robot, models.ball),
        yaw_rad_(yaw_rad),
        end_s_(end_s) {}

  bool next(SourcedFrame& out) override {
    if (index_ >= renderer_.frameCount() || renderer_.frameTime_s(index_) > end_s_) return false;
    perception::RenderedFrame rendered = renderer_.renderFrame(index_, yaw_rad_);
    const Clock::time_point started = Clock::now();
    out.frame = detector_.detect(rendered.left, rendered.right, rendered.poses, index_, rendered.truth.time_s);
    timed_s_ += secondsSince(started);
    out.origins.clear();
    for (const perception::StereoCandidate& candidate : out.frame.candidates) {
      const bool ball = rendered.truth.released && perception::candidateIsBall(candidate, rendered.truth, rendered.poses);
      out.origins.push_back(ball ? perception::kBallOrigin : 1);
    }
    out.truth = rendered.truth.ball;
    out.left_image = std::move(rendered.left);
    out.left_detections = detector_.lastLeft();
    ++index_;
    return true;
  }

 private:
  perception::SceneRenderer renderer_;
  perception::Detector detector_;
  double yaw_rad_, end_s_;
  int index_ = 0;
};

void addTriangulationErrors(const SourcedFrame& f, const Eigen::Vector3d& camera_m, TrackingFigures& figures) {
  const double distance = (f.truth.position_m - camera_m).norm();
  if (std::abs(distance - kTriangulationRange_m) > kTriangulationBand_m) return;
  for (std::size_t c = 0; c < f.frame.candidates.size(); ++c) {
    if (f.origins[c] != perception::kBallOrigin) continue;
    figures.triangulation_errors_m.push_back((f.frame.candidates[c].position_W_m - f.truth.position_m).norm());
  }
}

int plotBin(double before_s) { return static_cast<int>(before_s / kPlotBin_s); }

/// The no-drag ablation: the same frames, c_d pinned at 0; the errors at 300 ms only.
void noDragPass(const TrackingModels& models, const ball_task::TaskIssuer& issuer,
                const std::vector<perception::StereoFrame>& frames, const TruthImpact& truth,
                const Eigen::Vector3d& target_m, TrackingFigures& figures) {
  perception::TrackerSettings settings = perception::defaultTrackerSettings(models.ball.ball);
  settings.drag_estimated = false;
  perception::Tracker tracker(settings);
  std::optional<perception::HitPrediction> at_lead;
  for (const perception::StereoFrame& frame : frames) {
    tracker.process(frame);
    const ball_task::TrackedTask task = issuer.decide(tracker.chosen(), true, settings, target_m, false);
    if (!truth.first_touch || !task.prediction) continue;
    const double before = truth.first_touch->time_s - frame.time_s;
    const double error = (task.prediction->ball.position_m - truth.first_touch->ball.position_m).norm();
    if (before >= 0.0 && before <= kPlotSpan_s) figures.nodrag_binned[plotBin(before)].push_back(error);
    if (before >= kLeadForErrors_s) at_lead = task.prediction;
  }
  if (!at_lead) return;
  figures.nodrag_point_errors_m.push_back((at_lead->ball.position_m - truth.first_touch->ball.position_m).norm());
  figures.nodrag_time_errors_s.push_back(std::abs(at_lead->time_s - truth.first_touch->time_s));
}

/// What one throw's frames add up to, before they join the run's figures.
struct ThrowScore {
  std::set<int> false_ids;
  bool tracked = false;
  std::optional<perception::HitPrediction> at_lead;
  std::optional<double> drag_at_lead;
};

nlohmann::ordered_json spread(const std::vector<double>& values) {
  return {{"median", lowerQuantile(values, 0.5)}, {"p95", lowerQuantile(values, 0.95)}, {"count", values.size()}};
}

}  // namespace

ThrowTracking::ThrowTracking(TrackingModels models, ThrowTrackingSettings settings)
    : models_(std::move(models)),
      settings_(settings),
      issuer_(models_.ball, models_.robot, models_.batting, models_.max_hit_sigma_m),
      truth_planner_(models_.ball, models_.robot, models_.batting) {}

void ThrowTracking::track(const ball::Throw& thrown, int index, TrackingSinks& sinks, TrackingFigures& figures) const {
  const TruthImpact truth{ball::firstContactSphereCrossing(thrown.release, issuer_.region(), models_.ball.ball),
                          truth_planner_.plan(thrown.release, thrown.return_target_m)};
  const double end_s = truth.first_touch ? truth.first_touch->time_s : kNoImpactDuration_s;
  // The robot faces the thrower it sees (the yaw joint turns the cameras with it).
  const double yaw = std::atan2(thrown.thrower_m.y(), thrown.thrower_m.x());
  const perception::StereoPose poses = perception::RigKinematics(models_.robot).cameraPoses(yaw, Eigen::Vector2d::Zero());
  const std::uint64_t seed = settings_.seed * 1000003U + static_cast<std::uint64_t>(index);
  std::unique_ptr<ThrowFrameSource> source;
  if (settings_.image_detections) {
    source = std::make_unique<RenderedThrowSource>(models_, settings_, thrown, yaw, end_s, seed);
  } else {
    source = std::make_unique<SyntheticThrowSource>(models_, settings_, thrown, poses, end_s, seed);
  }
  perception::Tracker tracker(perception::defaultTrackerSettings(models_.ball.ball));
  OverlayPainter painter(poses.left, models_.ball.ball);
  TrackLabels labels;
  ThrowScore score;
  std::vector<perception::StereoFrame> frames;
  double tracker_s = 0.0;
  SourcedFrame f;
  while (source->next(f)) {
    addTriangulationErrors(f, poses.left.world_from_camera.translation(), figures);
    const Clock::time_point started = Clock::now();
    const perception::TrackerFrameStats stats = tracker.process(f.frame);
    tracker_s += secondsSince(started);
    labels.add(tracker, f.origins);
    const perception::Track* chosen = tracker.chosen();
    for (const perception::Track& t : tracker.tracks()) {
      if (t.status == perception::TrackStatus::kConfirmed && !labels.onBall(t.id)) score.false_ids.insert(t.id);
    }
    // The return target: where this track started (the thrower's hand), as the robot would know it.
    const Eigen::Vector3d target_m = chosen != nullptr ? chosen->start_position_m : thrown.return_target_m;
    const Clock::time_point plan_started = Clock::now();
    const ball_task::TrackedTask task =
        issuer_.decide(chosen, !tracker.tracks().empty(), tracker.settings(), target_m, settings_.plan_every_frame);
    if (task.plan) {
      figures.planning_time_s += secondsSince(plan_started);
      ++figures.planned_frames;
    }
    ++figures.decisions[std::string(ball_task::decisionName(task.decision))];
    figures.tasks_issued += task.decision == ball_task::TaskDecision::kIssued ? 1 : 0;
    const FrameTruthView view{&f.origins, &labels, &f.truth, &truth};
    writeTrackRow(sinks.tracks, index, f.frame, stats, chosen, view);
    writePredictionRow(sinks.predictions, index, f.frame, task, chosen, view);
    if (sinks.video != nullptr && !f.left_image.empty()) {
      painter.draw(f.left_image, {&f.frame, &f.left_detections, &tracker, &task,
                                  fmt::format("throw {}  {}", index, overlayCaption(f.frame, task))});
      sinks.video->write(f.left_image);
    }
    frames.push_back(f.frame);
    if (!truth.first_touch) continue;
    const double before = truth.first_touch->time_s - f.frame.time_s;
    const bool on_ball = chosen != nullptr && labels.onBall(chosen->id);
    if (task.prediction && on_ball && before >= 0.0 && before <= kPlotSpan_s) {
      figures.binned[plotBin(before)].push_back(
          (task.prediction->ball.position_m - truth.first_touch->ball.position_m).norm());
    }
    if (before < kLeadForErrors_s) continue;
    score.tracked = score.tracked || on_ball;
    score.at_lead = on_ball ? task.prediction : std::nullopt;
    score.drag_at_lead = on_ball ? std::optional<double>(chosen->estimate.dragCoefficient()) : std::nullopt;
  }
  ++figures.throws;
  figures.frames += static_cast<int>(frames.size());
  figures.tracking_time_s += source->timed_s() + tracker_s;
  figures.false_tracks += static_cast<int>(score.false_ids.size());
  if (!truth.first_touch) return;
  ++figures.throws_with_impact;
  figures.tracked += score.tracked ? 1 : 0;
  if (score.at_lead) {
    figures.point_errors_m.push_back((score.at_lead->ball.position_m - truth.first_touch->ball.position_m).norm());
    figures.time_errors_s.push_back(std::abs(score.at_lead->time_s - truth.first_touch->time_s));
    figures.drag_estimates.push_back(*score.drag_at_lead);
  }
  noDragPass(models_, issuer_, frames, truth, thrown.return_target_m, figures);
}

void addTrackingFigures(nlohmann::ordered_json& json, const TrackingFigures& f) {
  json["throws_with_impact"] = f.throws_with_impact;
  json["frames"] = f.frames;
  json["tracked_rate"] = f.throws_with_impact > 0 ? static_cast<double>(f.tracked) / f.throws_with_impact : kNaN;
  json["false_tracks_per_100_throws"] = f.throws > 0 ? 100.0 * f.false_tracks / f.throws : kNaN;
  double sum2 = 0.0;
  for (const double e : f.triangulation_errors_m) sum2 += e * e;
  json["triangulation_rms_m"] =
      f.triangulation_errors_m.empty() ? kNaN : std::sqrt(sum2 / static_cast<double>(f.triangulation_errors_m.size()));
  json["triangulation_candidates_at_3m"] = f.triangulation_errors_m.size();
  json["hit_point_error_m_at_300ms"] = spread(f.point_errors_m);
  json["hit_time_error_s_at_300ms"] = spread(f.time_errors_s);
  json["drag_coefficient_at_300ms"] = spread(f.drag_estimates);
  json["no_drag"] = {{"hit_point_error_m_at_300ms", spread(f.nodrag_point_errors_m)},
                     {"hit_time_error_s_at_300ms", spread(f.nodrag_time_errors_s)}};
  json["frames_per_s"] = f.tracking_time_s > 0.0 ? f.frames / f.tracking_time_s : kNaN;
  json["planning_s_per_frame"] = f.planned_frames > 0 ? f.planning_time_s / f.planned_frames : kNaN;
  json["tasks_issued"] = f.tasks_issued;
  json["decisions"] = f.decisions;
}

PlotData predictionErrorData(const TrackingFigures& f) {
  PlotData data({"time_before_impact_s", "median_m", "p95_m", "no_drag_median_m", "no_drag_p95_m"});
  for (int bin = 0; bin * kPlotBin_s < kPlotSpan_s; ++bin) {
    const auto values = [bin](const std::map<int, std::vector<double>>& m) {
      const auto it = m.find(bin);
      return it == m.end() ? std::vector<double>{} : it->second;
    };
    data.addRow({(bin + 0.5) * kPlotBin_s, lowerQuantile(values(f.binned), 0.5), lowerQuantile(values(f.binned), 0.95),
                 lowerQuantile(values(f.nodrag_binned), 0.5), lowerQuantile(values(f.nodrag_binned), 0.95)});
  }
  return data;
}

PngPlot predictionErrorPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "prediction_error";
  plot.width_px = 1100;
  plot.height_px = 650;
  plot.commands = fmt::format(
      "# The error of the predicted first touch of the hitting region against the truth, over the\n"
      "# frames of all throws binned by the time before the true impact (20 ms bins): median and p95\n"
      "# with c_d estimated, and without the drag model (c_d = 0).\n"
      "set title {} noenhanced\nset xlabel 'time before impact (s)'\nset ylabel 'hit point error (m)'\n"
      "set logscale y\nset grid\nset xrange [*:*] reverse\nset key top right\n"
      "plot data_file using 1:2 with linespoints lw 2 title 'median, c_d estimated', \\\n"
      "     data_file using 1:3 with lines lw 1 dt 2 title 'p95, c_d estimated', \\\n"
      "     data_file using 1:4 with linespoints lw 2 title 'median, no drag model', \\\n"
      "     data_file using 1:5 with lines lw 1 dt 2 title 'p95, no drag model'\n",
      gnuplotString(title));
  return plot;
}

}  // namespace doggy::experiments
