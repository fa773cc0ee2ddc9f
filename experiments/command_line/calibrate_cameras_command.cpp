#include "calibrate_cameras_command.hpp"

#include <cmath>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "command_support.hpp"
#include "doggy/perception/stereo_calibration.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

namespace fs = std::filesystem;
constexpr int kMinimumPairs = 3;

/// The validated inputs: the corners of every pair with a board in both images.
struct ResolvedCameraCalibration {
  robot::RobotParameters parameters;
  perception::ChessboardPattern pattern;
  std::vector<fs::path> left_files, right_files;
  std::vector<std::vector<cv::Point2f>> left_corners, right_corners;
  std::vector<std::string> skipped;
};

/// One image, 8-bit grey, of the size `camera` says; throws UsageError naming the file.
cv::Mat readImage(const fs::path& file, const robot::CameraParameters& camera, const std::string& key,
                  const fs::path& params_file) {
  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  if (image.empty()) throw UsageError(fmt::format("{}: cannot read the image (not a PNG or JPEG file?)", file.string()));
  if (image.cols != camera.image_size_px.x() || image.rows != camera.image_size_px.y()) {
    throw UsageError(fmt::format("{}: {}x{} px, but {}.image_size_px in {} is {}x{}", file.string(), image.cols, image.rows,
                                 key, params_file.string(), camera.image_size_px.x(), camera.image_size_px.y()));
  }
  return image;
}

/// Reads every pair and finds the board; throws UsageError when too few pairs show it.
void findCorners(const CalibrateCamerasOptions& options, ResolvedCameraCalibration& run) {
  const robot::CameraRigParameters& rig = *run.parameters.cameras;
  std::string first_missing;
  for (std::size_t pair = 0; pair < run.left_files.size(); ++pair) {
    const cv::Mat left = readImage(run.left_files[pair], rig.left, "cameras.left", options.common.params_file);
    const cv::Mat right = readImage(run.right_files[pair], rig.right, "cameras.right", options.common.params_file);
    auto left_corners = perception::findBoardCorners(left, run.pattern);
    auto right_corners = perception::findBoardCorners(right, run.pattern);
    if (left_corners && right_corners) {
      run.left_corners.push_back(std::move(*left_corners));
      run.right_corners.push_back(std::move(*right_corners));
      continue;
    }
    run.skipped.push_back(run.left_files[pair].filename().string());
    if (first_missing.empty()) first_missing = (left_corners ? run.right_files[pair] : run.left_files[pair]).string();
  }
  const std::size_t total = run.left_files.size();
  const std::size_t needed = std::max<std::size_t>(kMinimumPairs, (total + 1) / 2);
  if (run.left_corners.size() < needed) {
    throw UsageError(fmt::format("{}: no {} chessboard found (the board is in both images of {} of {} pairs; at "
                                 "least {} are needed: half of them, and 3)",
                                 first_missing, options.board.pattern, run.left_corners.size(), total, needed));
  }
}

ResolvedCameraCalibration resolveCameraCalibration(const CalibrateCamerasOptions& options) {
  ResolvedCameraCalibration run;
  run.pattern = resolvePattern(options.board);
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  run.parameters = loadCommonParameters(options.common);
  requireRig(run.parameters, options.common.params_file, "calibrate-cameras");
  run.left_files = listImages(options.left, "--left");
  run.right_files = listImages(options.right, "--right");
  if (run.left_files.size() != run.right_files.size()) {
    const bool left_longer = run.left_files.size() > run.right_files.size();
    const fs::path& unpaired = left_longer ? run.left_files[run.right_files.size()] : run.right_files[run.left_files.size()];
    throw UsageError(fmt::format("{}: has no partner: --left has {} images, --right {} (pairs are matched by sorted "
                                 "file name)",
                                 unpaired.string(), run.left_files.size(), run.right_files.size()));
  }
  findCorners(options, run);
  return run;
}

nlohmann::ordered_json cameraJson(const robot::CameraParameters& camera) {
  const auto list = [](const auto& v) { return std::vector<double>(v.data(), v.data() + v.size()); };
  return {{"focal_length_px", list(camera.focal_length_px)},
          {"principal_point_px", list(camera.principal_point_px)},
          {"distortion_k1_k2_p1_p2_k3", list(camera.distortion_k1_k2_p1_p2_k3)},
          {"position_m", list(camera.position_m)},
          {"pan_tilt_roll_rad", list(camera.pan_tilt_roll_rad)}};
}

Summary calibrationSummary(const CalibrateCamerasOptions& options, const ResolvedCameraCalibration& run,
                           const perception::StereoCalibration& result, const robot::CameraRigParameters& estimated) {
  const robot::CameraRigParameters& given = *run.parameters.cameras;
  Summary summary;
  summary["command"] = "calibrate-cameras";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["params"] = options.common.params_file.string();
  summary["left_images"] = options.left.string();
  summary["right_images"] = options.right.string();
  summary["pattern"] = {{"inner_columns", run.pattern.inner_columns},
                        {"inner_rows", run.pattern.inner_rows},
                        {"square_m", run.pattern.square_m}};
  summary["pairs"] = {{"total", run.left_files.size()}, {"used", result.pairs}, {"skipped", run.skipped}};
  summary["rms_px"] = {{"left", result.left.rms_px}, {"right", result.right.rms_px}, {"stereo", result.stereo_rms_px}};
  summary["left"] = {{"estimated", cameraJson(estimated.left)}, {"given", cameraJson(given.left)}};
  summary["right"] = {{"estimated", cameraJson(estimated.right)}, {"given", cameraJson(given.right)}};
  summary["baseline_m"] = {{"estimated", (estimated.right.position_m - estimated.left.position_m).norm()},
                           {"given", (given.right.position_m - given.left.position_m).norm()}};
  summary["left_pose"] = "given";
  return summary;
}

int calibrateCameras(const CalibrateCamerasOptions& options, const ResolvedCameraCalibration& run, spdlog::logger& log,
                     Clock::time_point started) {
  const robot::CameraRigParameters& given = *run.parameters.cameras;
  log.info("calibrate-cameras: the board is in both images of {} of {} pairs; calibrating...", run.left_corners.size(),
           run.left_files.size());
  const perception::StereoCalibration result = perception::calibrateStereo(
      run.left_corners, run.right_corners, run.pattern, given.left.image_size_px, given.right.image_size_px);
  robot::RobotParameters calibrated = run.parameters;
  calibrated.cameras = perception::calibratedRig(given, result);
  const std::string text = robot::formatParameters(calibrated);
  Summary summary = calibrationSummary(options, run, result, *calibrated.cameras);
  OutputDirectory out = OutputDirectory::create(options.common.out_dir, {"parameters.yaml", "summary.json"});
  // The result must load as every parameter file does (a wild estimate, e.g. a principal point
  // outside the image from degenerate views, is refused here rather than by the next command):
  // then the set is summary.json alone, and no earlier parameters.yaml stays beside it.
  try {
    robot::parseParameters(text, "parameters.yaml");
  } catch (const robot::ParameterError& error) {
    summary["status"] = "invalid result";
    summary["message"] = error.what();
    writeSummary(out, summary);
    out.commit();
    log.error("calibrate-cameras: the calibrated rig is no valid parameter file: {}; wrote {} (summary.json, no "
              "parameters.yaml)",
              error.what(), out.path().string());
    return kExitFailure;
  }
  summary["status"] = "calibrated";
  summary["message"] = "";
  out.writeFile("parameters.yaml", text);
  writeSummary(out, summary);
  out.commit();
  log.info("calibrate-cameras: RMS reprojection error left {:.3f} px, right {:.3f} px, stereo {:.3f} px; baseline {:.4f} m "
           "(given {:.4f} m)",
           result.left.rms_px, result.right.rms_px, result.stereo_rms_px,
           (calibrated.cameras->right.position_m - calibrated.cameras->left.position_m).norm(),
           (given.right.position_m - given.left.position_m).norm());
  log.info("calibrate-cameras: wrote {} (parameters.yaml, summary.json) in {:.1f} s", out.path().string(),
           secondsSince(started));
  return kExitOk;
}

}  // namespace

int runCalibrateCameras(const CalibrateCamerasOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, UsageError>(
      "calibrate-cameras", streams, [&options] { return resolveCameraCalibration(options); },
      [&](const ResolvedCameraCalibration& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("calibrate-cameras", streams.err);
        return calibrateCameras(options, run, *log, started);
      });
}

Subcommand addCalibrateCamerasCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "calibrate-cameras",
      "Calibrate the stereo camera from chessboard image pairs (OpenCV: findChessboardCorners and cornerSubPix, "
      "each camera by calibrateCamera, then both together by stereoCalibrate). Writes parameters.yaml (the "
      "--params file with the calibrated cameras section) and summary.json (the RMS reprojection errors, the "
      "estimated and given values) into --out.");
  auto options = std::make_shared<CalibrateCamerasOptions>();
  addCommonOptions(*command, options->common, kCalibrateCamerasDefaultOutDir);
  command
      ->add_option("--left", options->left,
                   "the left camera's images (PNG or JPEG, of the size cameras.left.image_size_px): every image in "
                   "the folder DIR, or with DIR/PREFIX those whose names start with PREFIX; required")
      ->required()
      ->type_name("DIR[/PREFIX]");
  command
      ->add_option("--right", options->right,
                   "the right camera's images, as --left; the i-th left and right images by sorted file name are one "
                   "pair; required")
      ->required()
      ->type_name("DIR[/PREFIX]");
  addChessboardOptions(*command, options->board, true);
  command->footer(
      "The --params file gives each camera's image size and the left camera's pose on the yaw body, which "
      "parameters.yaml keeps: a chessboard shows where the cameras are relative to each other, not where the rig "
      "sits on the robot. The right camera's pose follows from the left one's and the stereo extrinsics. A pair "
      "without the board in both images is skipped (summary.json lists it).\n"
      "Exit status: 0 calibrated; 1 the result is no valid parameter file (summary.json names the key; no "
      "parameters.yaml is written, and none of an earlier run stays in --out) or an output could not be written; 2 bad option value, a parameter file without a cameras section, image sets "
      "that do not pair up, an unreadable image or one of another size than its camera's, or the board in fewer "
      "than half of the pairs (or than 3) (one line naming the file; nothing is written), or an --out that cannot "
      "be written.");
  return Subcommand{command, [options](const CommandStreams& streams) { return runCalibrateCameras(*options, streams); }};
}

}  // namespace doggy::experiments
