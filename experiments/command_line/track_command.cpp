#include "track_command.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <spdlog/spdlog.h>

#include "camera_calibration_options.hpp"
#include "command_support.hpp"
#include "csv_writer.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "doggy/ball/throws.hpp"
#include "doggy/ball_task/tracked_task.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/detection.hpp"
#include "doggy/perception/scene_renderer.hpp"
#include "doggy/perception/synthetic_candidates.hpp"
#include "doggy/perception/tracker.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

namespace fs = std::filesystem;
constexpr int kMaxThrows = 100000;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The errors are those of the prediction made this long before the true impact.
constexpr double kLeadForErrors_s = 0.3;
// The triangulation figure: ball candidates at 3 m ± this from the left camera.
constexpr double kTriangulationRange_m = 3.0, kTriangulationBand_m = 0.25;
// A track is on the ball when at least this share of its candidates came from the ball.
constexpr double kOnBallShare = 0.8;
// Without an impact the frames run this long after the release.
constexpr double kNoImpactDuration_s = 1.2;
// The prediction-error plot's bins of time before impact.
constexpr double kPlotBin_s = 0.02, kPlotSpan_s = 0.7;


struct ResolvedTrack {
  robot::RobotParameters robot;
  ball::BallParameters ball;
  problems::BattingConfig batting;
  fs::path ball_file;
  std::vector<ball::Throw> throws;
};

bool isVideo(const fs::path& path) {
  static const std::set<std::string> kVideo = {".avi", ".mp4", ".mkv", ".mov", ".webm"};
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return fs::is_regular_file(path) && kVideo.contains(ext);
}

/// The frame count of one camera's recording, its size and rate checked against the rig.
std::size_t checkRecording(const fs::path& path, const std::string& option, const robot::CameraParameters& camera,
                           double frame_rate_Hz, const std::string& key, const fs::path& params_file) {
  const auto size_error = [&](const std::string& file, int cols, int rows) {
    return UsageError(fmt::format("{}: {}x{} px, but {}.image_size_px in {} is {}x{}", file, cols, rows, key,
                                  params_file.string(), camera.image_size_px.x(), camera.image_size_px.y()));
  };
  if (isVideo(path)) {
    cv::VideoCapture video(path.string());
    if (!video.isOpened()) throw UsageError(fmt::format("{}: cannot open the video ({})", path.string(), option));
    const int cols = static_cast<int>(video.get(cv::CAP_PROP_FRAME_WIDTH));
    const int rows = static_cast<int>(video.get(cv::CAP_PROP_FRAME_HEIGHT));
    if (cols != camera.image_size_px.x() || rows != camera.image_size_px.y()) throw size_error(path.string(), cols, rows);
    const double fps = video.get(cv::CAP_PROP_FPS);
    if (!(std::abs(fps - frame_rate_Hz) <= 0.01 * frame_rate_Hz)) {
      throw UsageError(fmt::format("{}: {} frames/s, but cameras.frame_rate_Hz in {} is {}", path.string(), fps,
                                   params_file.string(), frame_rate_Hz));
    }
    return static_cast<std::size_t>(std::max(0.0, video.get(cv::CAP_PROP_FRAME_COUNT)));
  }
  const std::vector<fs::path> files = listImages(path, option);
  for (const fs::path& file : files) {
    const cv::Mat image = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
    if (image.empty()) throw UsageError(fmt::format("{}: cannot read the image (not a PNG or JPEG file?)", file.string()));
    if (image.cols != camera.image_size_px.x() || image.rows != camera.image_size_px.y()) {
      throw size_error(file.string(), image.cols, image.rows);
    }
  }
  return files.size();
}

/// --left/--right: the recordings checked, then the detector; while there is none, a usage error.
void resolveRecordings(const TrackOptions& options, const robot::RobotParameters& robot) {
  if (options.left.empty() != options.right.empty()) {
    throw UsageError(options.left.empty() ? "--left: missing (--right needs it)" : "--right: missing (--left needs it)");
  }
  const robot::CameraRigParameters& rig = requireRig(robot, options.common.params_file, "track");
  const std::size_t left = checkRecording(options.left, "--left", rig.left, rig.frame_rate_Hz, "cameras.left",
                                          options.common.params_file);
  const std::size_t right = checkRecording(options.right, "--right", rig.right, rig.frame_rate_Hz, "cameras.right",
                                           options.common.params_file);
  if (left != right) {
    throw UsageError(fmt::format("{}: {} frames, but {} has {} (frames are paired in order)", options.left.string(),
                                 left, options.right.string(), right));
  }
  // The recordings are sound; following the ball through them (the detector, then the tracker
  // without a truth to score against) is not written yet.
  throw UsageError(fmt::format("{}: tracking recorded frame pairs ({} of them) is not implemented yet; the image "
                               "pipeline runs on rendered throws (--detections images)",
                               options.left.string(), left));
}

void checkOptions(const TrackOptions& options) {
  if (options.throws < 1 || options.throws > kMaxThrows) {
    throw UsageError(fmt::format("--throws: must be in [1, {}], got {}", kMaxThrows, options.throws));
  }
  if (!(options.sigma_px > 0.0 && options.sigma_px <= 10.0)) {
    throw UsageError(fmt::format("--sigma-px: must be in (0, 10], got {}", options.sigma_px));
  }
  if (!(options.occlusion >= 0.0 && options.occlusion < 1.0)) {
    throw UsageError(fmt::format("--occlusion: must be in [0, 1), got {}", options.occlusion));
  }
  if (!(options.max_hit_sigma_m > 0.0 && options.max_hit_sigma_m <= 1.0)) {
    throw UsageError(fmt::format("--max-hit-sigma-m: must be in (0, 1], got {}", options.max_hit_sigma_m));
  }
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
}

ResolvedTrack resolveTrack(const TrackOptions& options) {
  checkOptions(options);
  ResolvedTrack run;
  run.robot = loadCommonParameters(options.common);
  run.ball_file = options.ball_file.empty() ? ball::defaultBallFile() : options.ball_file;
  run.ball = ball::loadBallParameters(run.ball_file);
  const fs::path config_file = options.config_file.empty() ? problems::defaultBattingConfigFile() : options.config_file;
  run.batting = problems::loadBattingConfig(config_file);
  try {
    const ball_task::HitPlanner planner(run.ball, run.robot, run.batting);
  } catch (const std::invalid_argument& error) {
    throw UsageError(fmt::format("{}: horizon_s: {}", config_file.string(), error.what()));
  }
  if (!options.left.empty() || !options.right.empty()) {
    resolveRecordings(options, run.robot);
    return run;
  }
  requireRig(run.robot, options.common.params_file, "track");
  requireGnuplot();
  const ball::ThrowGenerator generator(run.ball, run.robot);
  try {
    for (int i = 0; i < options.throws; ++i) run.throws.push_back(generator.generate(options.seed, i));
  } catch (const ball::ThrowError& error) {
    throw UsageError(fmt::format("{}: {}", run.ball_file.string(), error.what()));
  }
  return run;
}

/// The q-quantile (element at q (n − 1) rounded down of the sorted values); NaN if empty.
double quantile(std::vector<double> values, double q) {
  std::sort(values.begin(), values.end());
  return values.empty() ? kNaN : values[static_cast<std::size_t>(q * static_cast<double>(values.size() - 1))];
}

nlohmann::ordered_json spread(const std::vector<double>& values) {
  return {{"median", quantile(values, 0.5)}, {"p95", quantile(values, 0.95)}, {"count", values.size()}};
}

/// One throw's frames, kept for the no-drag pass.
struct ThrowFrames {
  std::vector<perception::StereoFrame> frames;
  std::vector<std::vector<int>> origins;
  std::vector<ball::BallState> truth;
  /// --detections images: the detector's time alone, s (rendering the scenes is not the robot's
  /// work); negative: the source's whole time counts.
  double detection_time_s = -1.0;
};

/// Which object each track's candidates came from.
struct TrackLabels {
  std::map<int, std::pair<int, int>> counts;  ///< id → (ball, other)
  void add(const perception::Tracker& tracker, const std::vector<int>& origins) {
    for (const perception::Track& t : tracker.tracks()) {
      if (t.candidate < 0) continue;
      auto& [ball_hits, other] = counts[t.id];
      (origins[static_cast<std::size_t>(t.candidate)] == perception::kBallOrigin ? ball_hits : other) += 1;
    }
  }
  bool onBall(int id) const {
    const auto it = counts.find(id);
    if (it == counts.end()) return false;
    const auto [ball_hits, other] = it->second;
    return ball_hits >= kOnBallShare * (ball_hits + other);
  }
};

/// The figures of a whole run, and the errors per time before impact for the plot.
struct Figures {
  int throws_with_impact = 0, tracked = 0, false_tracks = 0, frames = 0, tasks_issued = 0;
  double tracking_time_s = 0.0, planning_time_s = 0.0;
  int planned_frames = 0;
  std::vector<double> triangulation_errors_m, point_errors_m, time_errors_s, nodrag_point_errors_m,
      nodrag_time_errors_s, drag_estimates;
  std::map<int, std::vector<double>> binned, nodrag_binned;  ///< bin → point errors
  std::map<std::string, int> decisions;
};

struct TruthImpact {
  std::optional<ball::ContactSphereCrossing> first_touch;
  ball_task::HitPlan plan;
};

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

/// The task-issuing half of one frame: predictions.csv's row.
void writePrediction(CsvWriter& csv, int throw_index, const perception::StereoFrame& frame, const TruthImpact& truth,
                     const ball_task::TrackedTask& task, const perception::Track* chosen) {
  const Eigen::Vector3d nan3 = Eigen::Vector3d::Constant(kNaN);
  const bool impact = truth.first_touch.has_value();
  const auto& p = task.prediction;
  csv.add(static_cast<std::int64_t>(throw_index)).add(static_cast<std::int64_t>(frame.index)).add(frame.time_s);
  csv.add(impact ? truth.first_touch->time_s - frame.time_s : kNaN);
  csv.addText(ball_task::decisionName(task.decision));
  csv.add(static_cast<std::int64_t>(chosen != nullptr ? chosen->id : -1));
  csv.add(p ? p->time_s : kNaN).add(p ? p->ball.position_m : nan3);
  csv.add(p ? p->pointSigma_m() : kNaN).add(p ? p->time_sigma_s : kNaN);
  csv.add(p && impact ? (p->ball.position_m - truth.first_touch->ball.position_m).norm() : kNaN);
  csv.add(p && impact ? p->time_s - truth.first_touch->time_s : kNaN);
  const bool planned = task.plan.has_value() && task.plan->contact.has_value();
  csv.addText(task.plan ? ball_task::statusName(task.plan->status) : "-");
  csv.add(planned ? task.plan->issue_time_s : kNaN).add(planned ? task.plan->task.hit_time_s : kNaN);
  csv.add(planned ? task.plan->task.position_m : nan3).add(planned && task.plan->choice ? task.plan->task.velocity_mps : nan3);
  const bool true_planned = truth.plan.contact.has_value();
  csv.addText(ball_task::statusName(truth.plan.status));
  csv.add(true_planned ? truth.plan.contact->time_s - frame.time_s : kNaN);
  csv.add(true_planned ? truth.plan.task.position_m : nan3);
  csv.endRow();
}

void writeTrackRow(CsvWriter& csv, int throw_index, const perception::StereoFrame& frame, const std::vector<int>& origins,
                   const perception::TrackerFrameStats& stats, const perception::Track* chosen, const TrackLabels& labels,
                   const ball::BallState& truth) {
  const Eigen::Vector3d nan3 = Eigen::Vector3d::Constant(kNaN);
  csv.add(static_cast<std::int64_t>(throw_index)).add(static_cast<std::int64_t>(frame.index)).add(frame.time_s);
  csv.add(static_cast<std::int64_t>(stats.candidates));
  csv.add(static_cast<std::int64_t>(std::count(origins.begin(), origins.end(), perception::kBallOrigin)));
  csv.add(static_cast<std::int64_t>(stats.tentative)).add(static_cast<std::int64_t>(stats.confirmed));
  csv.add(static_cast<std::int64_t>(chosen != nullptr ? chosen->id : -1));
  csv.add(static_cast<std::int64_t>(chosen != nullptr ? (labels.onBall(chosen->id) ? 1 : 0) : -1));
  csv.add(chosen != nullptr ? chosen->score : kNaN);
  if (chosen != nullptr) {
    const perception::BallEstimate& e = chosen->estimate;
    csv.add(Eigen::Vector3d(e.mean.head<3>())).add(Eigen::Vector3d(e.mean.segment<3>(3))).add(e.mean(6));
    csv.add(std::sqrt(e.covariance.topLeftCorner<3, 3>().trace())).add(std::sqrt(e.covariance(6, 6)));
  } else {
    csv.add(nan3).add(nan3).add(kNaN).add(kNaN).add(kNaN);
  }
  csv.add(truth.position_m);
  csv.endRow();
}

/// The frames of one throw rendered as stereo images (robot/perception, scene_renderer.hpp) and
/// put through the image detector: the whole pipeline of docs/perception.md. A candidate is the
/// ball's when the renderer's truth says so (candidateIsBall); every other is clutter.
ThrowFrames renderAndDetect(const TrackOptions& options, const ResolvedTrack& run, const ball::Throw& thrown,
                            double end_s, int index) {
  const perception::SceneKind scene =
      options.scene == "clutter" ? perception::SceneKind::kClutter : perception::SceneKind::kPlain;
  const double yaw = std::atan2(thrown.thrower_m.y(), thrown.thrower_m.x());
  perception::SceneRenderer renderer(run.robot, run.ball, thrown.release, thrown.flight_time_s, scene,
                                     options.seed * 1000003U + static_cast<std::uint64_t>(index));
  perception::Detector detector(run.robot, run.ball);
  ThrowFrames result;
  result.detection_time_s = 0.0;
  for (int i = 0; i < renderer.frameCount() && renderer.frameTime_s(i) <= end_s; ++i) {
    const perception::RenderedFrame rendered = renderer.renderFrame(i, yaw);
    const Clock::time_point detection_started = Clock::now();
    perception::StereoFrame frame = detector.detect(rendered.left, rendered.right, rendered.poses, i, rendered.truth.time_s);
    result.detection_time_s += secondsSince(detection_started);
    std::vector<int> origins;
    for (const perception::StereoCandidate& candidate : frame.candidates) {
      origins.push_back(rendered.truth.released && perception::candidateIsBall(candidate, rendered.truth, rendered.poses)
                            ? perception::kBallOrigin
                            : 1);
    }
    result.frames.push_back(std::move(frame));
    result.origins.push_back(std::move(origins));
    result.truth.push_back(rendered.truth.ball);
  }
  return result;
}

/// The frames of one throw from the synthetic source, with the tracker's time measured.
ThrowFrames synthesise(const TrackOptions& options, const ResolvedTrack& run, const ball::Throw& thrown, double end_s,
                       int index) {
  if (options.detections == "images") return renderAndDetect(options, run, thrown, end_s, index);
  perception::SyntheticSourceSettings settings;
  settings.scene = options.scene == "clutter" ? perception::SyntheticScene::kClutter : perception::SyntheticScene::kPlain;
  settings.centroid_sigma_px = options.sigma_px;
  settings.occlusion_probability = options.occlusion;
  settings.frame_rate_hz = run.robot.cameras->frame_rate_Hz;
  // The robot faces the thrower it sees (the yaw joint turns the cameras with it).
  const double yaw = std::atan2(thrown.thrower_m.y(), thrown.thrower_m.x());
  const perception::RigKinematics kinematics(run.robot);
  perception::SyntheticCandidateSource source(kinematics.cameraPoses(yaw, Eigen::Vector2d::Zero()), run.ball.ball,
                                              thrown.release, thrown.thrower_m, end_s, settings,
                                              options.seed * 1000003U + static_cast<std::uint64_t>(index));
  ThrowFrames result;
  while (auto frame = source.next()) {
    result.frames.push_back(std::move(*frame));
    result.origins.push_back(source.origins());
    result.truth.push_back(source.truth());
  }
  return result;
}

/// The distance of `point` from the left camera of the throw's rig (for the 3 m figure).
void addTriangulationErrors(const ThrowFrames& frames, const Eigen::Vector3d& camera_m, Figures& figures) {
  for (std::size_t k = 0; k < frames.frames.size(); ++k) {
    const double distance = (frames.truth[k].position_m - camera_m).norm();
    if (std::abs(distance - kTriangulationRange_m) > kTriangulationBand_m) continue;
    for (std::size_t c = 0; c < frames.frames[k].candidates.size(); ++c) {
      if (frames.origins[k][c] != perception::kBallOrigin) continue;
      figures.triangulation_errors_m.push_back((frames.frames[k].candidates[c].position_W_m - frames.truth[k].position_m).norm());
    }
  }
}

/// The no-drag ablation: the same frames, c_d pinned at 0; the errors at 300 ms only.
void noDragPass(const ResolvedTrack& run, const ball_task::TaskIssuer& issuer, const ThrowFrames& frames,
                const TruthImpact& truth, const Eigen::Vector3d& target_m, Figures& figures) {
  perception::TrackerSettings settings = perception::defaultTrackerSettings(run.ball.ball);
  settings.drag_estimated = false;
  perception::Tracker tracker(settings);
  std::optional<perception::HitPrediction> at_lead;
  for (const perception::StereoFrame& frame : frames.frames) {
    tracker.process(frame);
    const ball_task::TrackedTask task = issuer.decide(tracker.chosen(), true, settings, target_m, false);
    if (!truth.first_touch || !task.prediction) continue;
    const double before = truth.first_touch->time_s - frame.time_s;
    const double error = (task.prediction->ball.position_m - truth.first_touch->ball.position_m).norm();
    if (before >= 0.0 && before <= kPlotSpan_s) figures.nodrag_binned[static_cast<int>(before / kPlotBin_s)].push_back(error);
    if (before >= kLeadForErrors_s) at_lead = task.prediction;
  }
  if (!at_lead) return;
  figures.nodrag_point_errors_m.push_back((at_lead->ball.position_m - truth.first_touch->ball.position_m).norm());
  figures.nodrag_time_errors_s.push_back(std::abs(at_lead->time_s - truth.first_touch->time_s));
}

struct TrackOutputs {
  CsvWriter& tracks;
  CsvWriter& predictions;
};

/// One throw end to end: frames, tracking, predictions, tasks, and its share of the figures.
void trackThrow(const TrackOptions& options, const ResolvedTrack& run, const ball_task::TaskIssuer& issuer,
                const ball_task::HitPlanner& truth_planner, int index, TrackOutputs& out, Figures& figures) {
  const ball::Throw& thrown = run.throws[static_cast<std::size_t>(index)];
  TruthImpact truth{ball::firstContactSphereCrossing(thrown.release, issuer.region(), run.ball.ball),
                    truth_planner.plan(thrown.release, thrown.return_target_m)};
  const double end_s = truth.first_touch ? truth.first_touch->time_s : kNoImpactDuration_s;
  const Clock::time_point source_started = Clock::now();
  const ThrowFrames frames = synthesise(options, run, thrown, end_s, index);
  const double source_s = secondsSince(source_started);
  const double yaw = std::atan2(thrown.thrower_m.y(), thrown.thrower_m.x());
  addTriangulationErrors(frames, perception::RigKinematics(run.robot).cameraPoses(yaw, Eigen::Vector2d::Zero()).left.world_from_camera.translation(), figures);
  perception::Tracker tracker(perception::defaultTrackerSettings(run.ball.ball));
  TrackLabels labels;
  std::set<int> false_ids;
  bool tracked = false;
  std::optional<perception::HitPrediction> at_lead;
  std::optional<double> drag_at_lead;
  double tracker_s = 0.0;
  for (std::size_t k = 0; k < frames.frames.size(); ++k) {
    const perception::StereoFrame& frame = frames.frames[k];
    const Clock::time_point started = Clock::now();
    const perception::TrackerFrameStats stats = tracker.process(frame);
    tracker_s += secondsSince(started);
    labels.add(tracker, frames.origins[k]);
    const perception::Track* chosen = tracker.chosen();
    for (const perception::Track& t : tracker.tracks()) {
      if (t.status == perception::TrackStatus::kConfirmed && !labels.onBall(t.id)) false_ids.insert(t.id);
    }
    // The return target: where this track started (the thrower's hand), as the robot would know it.
    const Eigen::Vector3d target_m = chosen != nullptr ? chosen->start_position_m : thrown.return_target_m;
    const Clock::time_point plan_started = Clock::now();
    const ball_task::TrackedTask task =
        issuer.decide(chosen, !tracker.tracks().empty(), tracker.settings(), target_m, options.plan == "every-frame");
    if (task.plan) {
      figures.planning_time_s += secondsSince(plan_started);
      ++figures.planned_frames;
    }
    ++figures.decisions[std::string(ball_task::decisionName(task.decision))];
    figures.tasks_issued += task.decision == ball_task::TaskDecision::kIssued ? 1 : 0;
    writeTrackRow(out.tracks, index, frame, frames.origins[k], stats, chosen, labels, frames.truth[k]);
    writePrediction(out.predictions, index, frame, truth, task, chosen);
    if (!truth.first_touch) continue;
    const double before = truth.first_touch->time_s - frame.time_s;
    const bool on_ball = chosen != nullptr && labels.onBall(chosen->id);
    if (task.prediction && on_ball && before >= 0.0 && before <= kPlotSpan_s) {
      figures.binned[static_cast<int>(before / kPlotBin_s)].push_back(
          (task.prediction->ball.position_m - truth.first_touch->ball.position_m).norm());
    }
    if (before < kLeadForErrors_s) continue;
    tracked = tracked || on_ball;
    at_lead = on_ball ? task.prediction : std::nullopt;
    drag_at_lead = on_ball ? std::optional<double>(chosen->estimate.dragCoefficient()) : std::nullopt;
  }
  figures.frames += static_cast<int>(frames.frames.size());
  figures.tracking_time_s += (frames.detection_time_s >= 0.0 ? frames.detection_time_s : source_s) + tracker_s;
  figures.false_tracks += static_cast<int>(false_ids.size());
  if (!truth.first_touch) return;
  ++figures.throws_with_impact;
  figures.tracked += tracked ? 1 : 0;
  if (at_lead) {
    figures.point_errors_m.push_back((at_lead->ball.position_m - truth.first_touch->ball.position_m).norm());
    figures.time_errors_s.push_back(std::abs(at_lead->time_s - truth.first_touch->time_s));
    figures.drag_estimates.push_back(*drag_at_lead);
  }
  noDragPass(run, issuer, frames, truth, thrown.return_target_m, figures);
}

Summary makeSummary(const TrackOptions& options, const ResolvedTrack& run, const Figures& f, double max_hit_sigma_m) {
  Summary summary;
  summary["command"] = "track";
  summary["version"] = doggyVersion();
  summary["detections"] = options.detections;
  summary["scene"] = options.scene;
  summary["seed"] = options.seed;
  summary["throws"] = options.throws;
  summary["throws_with_impact"] = f.throws_with_impact;
  summary["ball_file"] = run.ball_file.string();
  summary["sigma_px"] = options.sigma_px;
  summary["occlusion"] = options.occlusion;
  summary["frames"] = f.frames;
  summary["tracked_rate"] = f.throws_with_impact > 0 ? static_cast<double>(f.tracked) / f.throws_with_impact : kNaN;
  summary["false_tracks_per_100_throws"] = 100.0 * f.false_tracks / options.throws;
  double sum2 = 0.0;
  for (const double e : f.triangulation_errors_m) sum2 += e * e;
  summary["triangulation_rms_m"] =
      f.triangulation_errors_m.empty() ? kNaN : std::sqrt(sum2 / static_cast<double>(f.triangulation_errors_m.size()));
  summary["triangulation_candidates_at_3m"] = f.triangulation_errors_m.size();
  summary["hit_point_error_m_at_300ms"] = spread(f.point_errors_m);
  summary["hit_time_error_s_at_300ms"] = spread(f.time_errors_s);
  summary["drag_coefficient_at_300ms"] = spread(f.drag_estimates);
  summary["no_drag"] = {{"hit_point_error_m_at_300ms", spread(f.nodrag_point_errors_m)},
                        {"hit_time_error_s_at_300ms", spread(f.nodrag_time_errors_s)}};
  summary["frames_per_s"] = f.tracking_time_s > 0.0 ? f.frames / f.tracking_time_s : kNaN;
  summary["planning_s_per_frame"] = f.planned_frames > 0 ? f.planning_time_s / f.planned_frames : kNaN;
  summary["max_hit_sigma_m"] = max_hit_sigma_m;
  summary["tasks_issued"] = f.tasks_issued;
  summary["decisions"] = f.decisions;
  summary["status"] = "ok";
  return summary;
}

PlotData errorPlotData(const Figures& f) {
  PlotData data({"time_before_impact_s", "median_m", "p95_m", "no_drag_median_m", "no_drag_p95_m"});
  for (int bin = 0; bin * kPlotBin_s < kPlotSpan_s; ++bin) {
    const auto values = [bin](const std::map<int, std::vector<double>>& m) {
      const auto it = m.find(bin);
      return it == m.end() ? std::vector<double>{} : it->second;
    };
    data.addRow({(bin + 0.5) * kPlotBin_s, quantile(values(f.binned), 0.5), quantile(values(f.binned), 0.95),
                 quantile(values(f.nodrag_binned), 0.5), quantile(values(f.nodrag_binned), 0.95)});
  }
  return data;
}

PngPlot errorPlot(const TrackOptions& options) {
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
      gnuplotString(fmt::format("doggy track: {} throws, {} scene, seed {}", options.throws, options.scene, options.seed)));
  return plot;
}

int track(const TrackOptions& options, const ResolvedTrack& run, spdlog::logger& log, Clock::time_point started) {
  OutputDirectory out = OutputDirectory::create(
      options.common.out_dir, {"tracks.csv", "predictions.csv", "summary.json", "prediction_error.png",
                               "prediction_error.dat", "prediction_error.gp"});
  AtomicFile tracks_file = out.open("tracks.csv");
  AtomicFile predictions_file = out.open("predictions.csv");
  CsvWriter tracks(tracks_file, tracksColumns());
  CsvWriter predictions(predictions_file, predictionColumns());
  TrackOutputs outputs{tracks, predictions};
  const ball_task::TaskIssuer issuer(run.ball, run.robot, run.batting, options.max_hit_sigma_m);
  const ball_task::HitPlanner truth_planner(run.ball, run.robot, run.batting);
  Figures figures;
  for (int i = 0; i < options.throws; ++i) trackThrow(options, run, issuer, truth_planner, i, outputs, figures);
  tracks_file.commit();
  predictions_file.commit();
  const std::string messages = renderPlot(out, errorPlot(options), errorPlotData(figures));
  if (!messages.empty()) log.warn("track: gnuplot: {}", distinctLines(messages));
  const Summary summary = makeSummary(options, run, figures, options.max_hit_sigma_m);
  writeSummary(out, summary);
  out.commit();
  log.info("track: {} throws, tracked rate {:.3f}, {:.1f} false tracks per 100 throws, hit point error at 300 ms "
           "median {:.4f} m; wrote {} in {:.2f} s",
           options.throws, summary["tracked_rate"].get<double>(), summary["false_tracks_per_100_throws"].get<double>(),
           quantile(figures.point_errors_m, 0.5), out.path().string(), secondsSince(started));
  return kExitOk;
}

}  // namespace

int runTrack(const TrackOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, ball::BallFileError, problems::ConfigError, UsageError, PlotError>(
      "track", streams, [&options] { return resolveTrack(options); },
      [&](const ResolvedTrack& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("track", streams.err);
        return track(options, run, *log, started);
      });
}

Subcommand addTrackCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "track",
      "Track thrown balls over stereo candidates (EKF with drag and on-line c_d, global assignment, physics "
      "plausibility), predict the hit and re-issue the batting task every frame; write tracks.csv, predictions.csv, "
      "summary.json and prediction_error.png.");
  auto options = std::make_shared<TrackOptions>();
  addCommonOptions(*command, options->common, "doggy-out/track");
  command->add_option("--seed", options->seed, "seed of the throws and the synthetic source; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command->add_option("--throws", options->throws, fmt::format("number of throws, in [1, {}]; default: 100", kMaxThrows))
      ->type_name("N");
  addChoiceOption(*command, "--scene", options->scene, {"plain", "clutter"},
                  "plain: the ball alone; clutter: with leaves, the thrower's head and static round objects "
                  "(default: plain)");
  addChoiceOption(*command, "--detections", options->detections, {"synthetic", "images"},
                  "synthetic: the candidate source without images (the true ball and clutter projected with "
                  "centroid noise and triangulated); images: every throw rendered as stereo images (the scenes of "
                  "doggy throw, about 4 s a throw) and put through the image detector (default: synthetic)");
  addChoiceOption(*command, "--plan", options->plan, {"every-frame", "off"},
                  "every-frame: run the hitting planner at every frame with a trusted track; off: predictions only "
                  "(default: every-frame)");
  command->add_option("--sigma-px", options->sigma_px, "synthetic centroid noise per image coordinate, px; default: 0.3")
      ->type_name("PX")
      ->check(finiteNumber());
  command->add_option("--occlusion", options->occlusion,
                      "synthetic: probability that an object is missed in one image in one frame; default: 0.05")
      ->type_name("P")
      ->check(finiteNumber());
  command
      ->add_option("--max-hit-sigma-m", options->max_hit_sigma_m,
                   "no task while the predicted hit point's uncertainty (RMS radius) is above this, m; default: 0.02")
      ->type_name("M")
      ->check(finiteNumber());
  command->add_option("--left", options->left,
                      "recorded left images (a folder of PNG/JPEG files, or DIR/PREFIX) or a video; needs --right; "
                      "checked against the rig, their tracking is not implemented yet")
      ->type_name("PATH");
  command->add_option("--right", options->right, "recorded right images or video, paired with --left in order")
      ->type_name("PATH");
  addBallOption(*command, options->ball_file);
  command
      ->add_option("--config", options->config_file,
                   fmt::format("batting config whose horizon and tolerances every task must satisfy; default: {}",
                               problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
  command->footer(
      "Exit status: 0 success; 1 an output or the plot could not be written; 2 bad option value, a folder that "
      "cannot be written, bad ball file, parameter file (or one without cameras), batting config, unreadable or "
      "mismatched recordings (size, frame rate, count), or --left/--right, whose tracking is not implemented "
      "yet (nothing is written).");
  return Subcommand{command, [options](const CommandStreams& streams) { return runTrack(*options, streams); }};
}

}  // namespace doggy::experiments
