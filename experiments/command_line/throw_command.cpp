#include "throw_command.hpp"

#include <cmath>
#include <optional>
#include <string>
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
#include "doggy/perception/detection.hpp"
#include "doggy/perception/scene_renderer.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

struct ResolvedThrow {
  robot::RobotParameters parameters;
  ball::BallParameters ball;
  std::filesystem::path ball_file;
  ball::Throw thrown;
  perception::SceneKind scene = perception::SceneKind::kPlain;
};

ResolvedThrow resolveThrow(const ThrowOptions& options) {
  ResolvedThrow run;
  const std::optional<perception::SceneKind> scene = perception::sceneKindFromName(options.scene);
  if (!scene) throw UsageError(fmt::format("--scene: must be plain or clutter, got '{}'", options.scene));
  run.scene = *scene;
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  run.parameters = loadCommonParameters(options.common);
  requireRig(run.parameters, options.common.params_file, "throw");
  run.ball_file = options.ball_file.empty() ? ball::defaultBallFile() : options.ball_file;
  run.ball = ball::loadBallParameters(run.ball_file);
  try {
    run.thrown = ball::ThrowGenerator(run.ball, run.parameters).generate(options.seed, 0);
  } catch (const ball::ThrowError& error) {
    throw UsageError(fmt::format("{}: {}", run.ball_file.string(), error.what()));
  }
  return run;
}

std::string imageName(const char* camera, int frame) { return fmt::format("{}-{:04d}.png", camera, frame); }

/// What the run measures against the truth.
struct Score {
  std::array<int, 2> visible{}, found{}, false_detections{};
  double centroid_sq = 0.0;
  int centroid_n = 0;
  int false_candidates = 0, true_candidate_frames = 0;
  double triangulation_sq = 0.0;
  int triangulation_n = 0;
  int frames = 0;
};

void scoreImage(const std::vector<perception::ImageDetection>& detections, const perception::BallImageTruth& truth,
                int camera, Score& score) {
  bool hit = false;
  for (const perception::ImageDetection& d : detections) {
    if (!perception::detectsBall(d, truth, true)) {
      ++score.false_detections[static_cast<std::size_t>(camera)];
      continue;
    }
    if (!hit && truth.whole_in_image) {  // a disc cut by the border has another centroid
      score.centroid_sq += 0.5 * (d.centre_px - truth.centre_px).squaredNorm();
      ++score.centroid_n;
    }
    hit = true;
  }
  if (truth.whole_in_image) {
    ++score.visible[static_cast<std::size_t>(camera)];
    if (hit) ++score.found[static_cast<std::size_t>(camera)];
  }
}

void scoreStereo(const perception::StereoFrame& frame, const perception::RenderedFrame& rendered, Score& score) {
  const Eigen::Vector3d rig_centre = 0.5 * (rendered.poses.left.world_from_camera.translation() +
                                            rendered.poses.right.world_from_camera.translation());
  const double distance = (rendered.truth.ball.position_m - rig_centre).norm();
  bool found = false;
  for (const perception::StereoCandidate& c : frame.candidates) {
    if (!perception::candidateIsBall(c, rendered.truth, rendered.poses)) {
      ++score.false_candidates;
      continue;
    }
    if (!found && distance >= 2.5 && distance <= 3.5) {
      score.triangulation_sq += (c.position_W_m - rendered.truth.ball.position_m).squaredNorm();
      ++score.triangulation_n;
    }
    found = true;
  }
  if (found) ++score.true_candidate_frames;
}

std::vector<std::string> truthColumns() {
  std::vector<std::string> columns = {"frame", "time_s", "released", "ball_x_m", "ball_y_m", "ball_z_m",
                                      "ball_vx_m_per_s", "ball_vy_m_per_s", "ball_vz_m_per_s"};
  for (const char* camera : {"left", "right"}) {
    for (const char* column : {"u_px", "v_px", "radius_px", "whole"}) columns.push_back(fmt::format("{}_{}", camera, column));
  }
  return columns;
}

void writeTruthRow(CsvWriter& csv, const perception::FrameTruth& truth) {
  csv.add(static_cast<std::int64_t>(truth.index)).add(truth.time_s).add(static_cast<std::int64_t>(truth.released));
  csv.add(truth.ball.position_m).add(truth.ball.velocity_m_per_s);
  for (const perception::BallImageTruth* image : {&truth.left, &truth.right}) {
    csv.add(image->centre_px.x()).add(image->centre_px.y()).add(image->radius_px);
    csv.add(static_cast<std::int64_t>(image->whole_in_image));
  }
  csv.endRow();
}

const std::vector<std::string> kDetectionColumns = {
    "frame", "time_s", "kind", "index", "u_px", "v_px", "radius_px", "score", "right_u_px", "right_v_px",
    "right_radius_px", "x_m", "y_m", "z_m", "var_x_m2", "var_y_m2", "var_z_m2", "epipolar_px", "is_ball"};

void writeDetectionRows(CsvWriter& csv, const perception::StereoFrame& frame, const perception::Detector& detector,
                        const perception::RenderedFrame& rendered) {
  const double nan = std::nan("");
  for (int camera = 0; camera < 2; ++camera) {
    const auto& detections = camera == 0 ? detector.lastLeft() : detector.lastRight();
    const auto& truth = camera == 0 ? rendered.truth.left : rendered.truth.right;
    for (std::size_t i = 0; i < detections.size(); ++i) {
      const perception::ImageDetection& d = detections[i];
      csv.add(static_cast<std::int64_t>(frame.index)).add(frame.time_s).addText(camera == 0 ? "left" : "right");
      csv.add(static_cast<std::int64_t>(i)).add(d.centre_px.x()).add(d.centre_px.y()).add(d.radius_px).add(d.score);
      for (int k = 0; k < 10; ++k) csv.add(nan);
      csv.add(static_cast<std::int64_t>(perception::detectsBall(d, truth, true)));
      csv.endRow();
    }
  }
  for (std::size_t i = 0; i < frame.candidates.size(); ++i) {
    const perception::StereoCandidate& c = frame.candidates[i];
    csv.add(static_cast<std::int64_t>(frame.index)).add(frame.time_s).addText("stereo").add(static_cast<std::int64_t>(i));
    csv.add(c.left.centre_px.x()).add(c.left.centre_px.y()).add(c.left.radius_px).add(c.left.score);
    csv.add(c.right.centre_px.x()).add(c.right.centre_px.y()).add(c.right.radius_px);
    csv.add(c.position_W_m).add(Eigen::Vector3d(c.covariance_m2.diagonal()));
    csv.add(c.epipolar_distance_px);
    csv.add(static_cast<std::int64_t>(perception::candidateIsBall(c, rendered.truth, rendered.poses)));
    csv.endRow();
  }
}

void writePng(const OutputDirectory& out, const std::string& name, const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", image, bytes)) throw OutputError(fmt::format("{}: cannot encode the PNG", name));
  out.writeFile(name, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

std::vector<std::string> throwOutputs(int frames, bool video) {
  std::vector<std::string> names = {"truth.csv", "detections.csv", "summary.json", "left.avi", "right.avi"};
  if (!video) {
    for (int frame = 0; frame < frames; ++frame) {
      names.push_back(imageName("left", frame));
      names.push_back(imageName("right", frame));
    }
  }
  return names;
}

/// Both cameras' video files (Motion JPEG in AVI, OpenCV's FFmpeg backend), opened in the staging folder.
struct VideoPair {
  cv::VideoWriter left, right;
  VideoPair(const OutputDirectory& out, double fps, const cv::Size& size) {
    const int fourcc = cv::VideoWriter::fourcc('M', 'J', 'P', 'G');
    for (auto [writer, name] : {std::pair{&left, "left.avi"}, std::pair{&right, "right.avi"}}) {
      if (!writer->open(out.stage(name).string(), cv::CAP_FFMPEG, fourcc, fps, size, true)) {
        throw OutputError(fmt::format("{}: OpenCV cannot open a Motion JPEG writer", name));
      }
    }
  }
};

double rate(int numerator, int denominator) { return denominator > 0 ? static_cast<double>(numerator) / denominator : 0.0; }

Summary throwSummary(const ThrowOptions& options, const ResolvedThrow& run, const perception::SceneRenderer& renderer,
                     const Score& score, double render_s, double detect_s, double total_s) {
  Summary summary;
  summary["command"] = "throw";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["params"] = options.common.params_file.string();
  summary["ball_file"] = run.ball_file.string();
  summary["seed"] = options.seed;
  summary["scene"] = options.scene;
  summary["output"] = options.video ? "video" : "png";
  summary["frames"] = score.frames;
  summary["pre_roll_frames"] = renderer.settings().pre_roll_frames;
  const ball::Throw& t = run.thrown;
  summary["throw"] = {{"release_m", {t.release.position_m.x(), t.release.position_m.y(), t.release.position_m.z()}},
                      {"release_velocity_m_per_s",
                       {t.release.velocity_m_per_s.x(), t.release.velocity_m_per_s.y(), t.release.velocity_m_per_s.z()}},
                      {"flight_time_s", t.flight_time_s},
                      {"aimed", t.aimed}};
  const perception::SceneLighting& l = renderer.lighting();
  summary["lighting"] = {{"gain", l.gain}, {"offset", l.offset}, {"drift_amplitude", l.drift_amplitude},
                         {"drift_period_s", l.drift_period_s},
                         {"ball_colour_bgr", {l.ball_colour_bgr.x(), l.ball_colour_bgr.y(), l.ball_colour_bgr.z()}}};
  const int image_frames = score.frames - 1;  // the first frame only starts the background
  summary["detection"] = {
      {"whole_ball_images", {{"left", score.visible[0]}, {"right", score.visible[1]}}},
      {"detection_rate", {{"left", rate(score.found[0], score.visible[0])}, {"right", rate(score.found[1], score.visible[1])}}},
      {"false_detections_per_frame",
       {{"left", rate(score.false_detections[0], image_frames)}, {"right", rate(score.false_detections[1], image_frames)}}},
      {"centroid_rms_px", score.centroid_n > 0 ? std::sqrt(score.centroid_sq / score.centroid_n) : 0.0},
      {"centroid_samples", score.centroid_n}};
  summary["stereo"] = {
      {"frames_with_the_ball", score.true_candidate_frames},
      {"false_candidates_per_frame", rate(score.false_candidates, image_frames)},
      {"triangulation_rms_m_at_2p5_to_3p5_m",
       score.triangulation_n > 0 ? std::sqrt(score.triangulation_sq / score.triangulation_n) : 0.0},
      {"triangulation_samples", score.triangulation_n}};
  summary["wall_time_s"] = {{"total", total_s}, {"render", render_s}, {"detect", detect_s}};
  summary["stereo_pairs_per_s_detection"] = detect_s > 0.0 ? score.frames / detect_s : 0.0;
  return summary;
}

int runOne(const ThrowOptions& options, const ResolvedThrow& run, spdlog::logger& log, Clock::time_point started) {
  perception::SceneRenderer renderer(run.parameters, run.ball, run.thrown.release, run.thrown.flight_time_s, run.scene,
                                     options.seed);
  perception::Detector detector(run.parameters, run.ball);
  const int frames = renderer.frameCount();
  log.info("throw: seed {}, {} scene, {} frames ({} before the release); rendering and detecting...", options.seed,
           options.scene, frames, renderer.settings().pre_roll_frames);
  OutputDirectory out = OutputDirectory::create(options.common.out_dir, throwOutputs(frames, options.video));
  AtomicFile truth_file = out.open("truth.csv");
  CsvWriter truth_csv(truth_file, truthColumns());
  AtomicFile detections_file = out.open("detections.csv");
  CsvWriter detections_csv(detections_file, kDetectionColumns);
  std::optional<VideoPair> videos;
  if (options.video) {
    const Eigen::Vector2i size = run.parameters.cameras->left.image_size_px;
    videos.emplace(out, run.parameters.cameras->frame_rate_Hz, cv::Size(size.x(), size.y()));
  }
  Score score;
  double render_s = 0.0, detect_s = 0.0;
  for (int index = 0; index < frames; ++index) {
    Clock::time_point t0 = Clock::now();
    const perception::RenderedFrame rendered = renderer.renderFrame(index);
    render_s += secondsSince(t0);
    t0 = Clock::now();
    const perception::StereoFrame frame =
        detector.detect(rendered.left, rendered.right, rendered.poses, index, rendered.truth.time_s);
    detect_s += secondsSince(t0);
    ++score.frames;
    if (index > 0) {
      scoreImage(detector.lastLeft(), rendered.truth.left, 0, score);
      scoreImage(detector.lastRight(), rendered.truth.right, 1, score);
      scoreStereo(frame, rendered, score);
    }
    writeTruthRow(truth_csv, rendered.truth);
    writeDetectionRows(detections_csv, frame, detector, rendered);
    if (videos) {
      videos->left.write(rendered.left);
      videos->right.write(rendered.right);
    } else {
      writePng(out, imageName("left", index), rendered.left);
      writePng(out, imageName("right", index), rendered.right);
    }
  }
  if (videos) {
    videos->left.release();
    videos->right.release();
  }
  truth_file.commit();
  detections_file.commit();
  writeSummary(out, throwSummary(options, run, renderer, score, render_s, detect_s, secondsSince(started)));
  out.commit();
  log.info("throw: wrote {} in {:.1f} s (rendering {:.1f} s, detection {:.2f} s: {:.0f} stereo pairs per second)",
           out.path().string(), secondsSince(started), render_s, detect_s, detect_s > 0 ? frames / detect_s : 0.0);
  return kExitOk;
}

}  // namespace

int runThrow(const ThrowOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, ball::BallFileError, UsageError>(
      "throw", streams, [&options] { return resolveThrow(options); },
      [&](const ResolvedThrow& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("throw", streams.err);
        return runOne(options, run, *log, started);
      });
}

Subcommand addThrowCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "throw",
      "Render one throw (the throw generator's, --seed) as the --params stereo rig at rest sees it: the ball "
      "shaded and motion-blurred, lighting and sensor noise, a plain or a clutter scene (leaves, the thrower, "
      "round things); run the ball detector and the stereo matcher on every pair and score them against the "
      "truth. Writes left-NNNN.png and right-NNNN.png (or left.avi and right.avi with --video), truth.csv, "
      "detections.csv and summary.json into --out.");
  auto options = std::make_shared<ThrowOptions>();
  addCommonOptions(*command, options->common, kThrowDefaultOutDir);
  command->add_option("--seed", options->seed, "seed of the throw and the scene; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command->add_option("--scene", options->scene, "plain (static background) or clutter; default: plain")
      ->type_name("NAME");
  addBallOption(*command, options->ball_file);
  command->add_flag("--video", options->video, "write left.avi and right.avi (Motion JPEG) instead of PNG pairs");
  command->footer(
      "The same options give the same images and figures (but the wall times).\n"
      "Exit status: 0 done; 1 an output could not be written; 2 bad option value (a --scene other than plain or "
      "clutter, a --seed that is not a non-negative integer), parameter file (one without a cameras section "
      "among them) or ball file; the message names the file and key; nothing is written.");
  return Subcommand{command, [options](const CommandStreams& streams) { return runThrow(*options, streams); }};
}

}  // namespace doggy::experiments
