#include "render_boards_command.hpp"

#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <spdlog/spdlog.h>

#include "command_support.hpp"
#include "doggy/perception/camera_geometry.hpp"
#include "doggy/perception/chessboard.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

constexpr int kMaxPairs = 1000;

struct ResolvedRender {
  robot::RobotParameters parameters;
  perception::ChessboardPattern pattern;
};

ResolvedRender resolveRender(const RenderBoardsOptions& options) {
  if (options.pairs < 1 || options.pairs > kMaxPairs) {
    throw UsageError(fmt::format("--pairs: must be in [1, {}], got {}", kMaxPairs, options.pairs));
  }
  ResolvedRender run;
  run.pattern = resolvePattern(options.board);
  if (std::string problem = OutputDirectory::problemWith(options.common.out_dir); !problem.empty()) {
    throw UsageError(problem);
  }
  run.parameters = loadCommonParameters(options.common);
  requireRig(run.parameters, options.common.params_file, "render-boards");
  return run;
}

std::string imageName(const char* camera, int pair) { return fmt::format("{}-{:03d}.png", camera, pair); }

std::vector<std::string> renderOutputs(int pairs) {
  std::vector<std::string> names = {"boards.csv", "summary.json"};
  for (int pair = 0; pair < pairs; ++pair) {
    names.push_back(imageName("left", pair));
    names.push_back(imageName("right", pair));
  }
  return names;
}

void writePng(const OutputDirectory& out, const std::string& name, const cv::Mat& image) {
  std::vector<unsigned char> bytes;
  if (!cv::imencode(".png", image, bytes)) throw OutputError(fmt::format("{}: cannot encode the PNG", name));
  out.writeFile(name, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

std::string boardsCsv(const std::vector<Eigen::Isometry3d>& poses, const perception::StereoPose& rig) {
  std::string csv =
      "pair,left_image,right_image,board_x_m,board_y_m,board_z_m,board_rx_rad,board_ry_rad,board_rz_rad,"
      "board_distance_m\n";
  for (std::size_t pair = 0; pair < poses.size(); ++pair) {
    const Eigen::AngleAxisd rotation(poses[pair].linear());
    const Eigen::Vector3d vector = rotation.angle() * rotation.axis();
    const Eigen::Vector3d& p = poses[pair].translation();
    const double distance = (p - rig.left.world_from_camera.translation()).norm();
    const int index = static_cast<int>(pair);
    csv += fmt::format("{},{},{},{},{},{},{},{},{},{}\n", pair, imageName("left", index), imageName("right", index),
                       p.x(), p.y(), p.z(), vector.x(), vector.y(), vector.z(), distance);
  }
  return csv;
}

int render(const RenderBoardsOptions& options, const ResolvedRender& run, spdlog::logger& log, Clock::time_point started) {
  const perception::RigKinematics kinematics(run.parameters);
  const perception::StereoPose rig = kinematics.cameraPoses(0.0, Eigen::Vector2d::Zero());
  const std::vector<Eigen::Isometry3d> poses = perception::randomBoardPoses(rig, run.pattern, options.pairs, options.seed);
  const perception::RenderSettings settings;
  log.info("render-boards: {} pairs of a {} board ({} m squares), seed {}; rendering...", options.pairs,
           options.board.pattern, run.pattern.square_m, options.seed);
  // One noise stream per camera, both from --seed.
  const std::vector<cv::Mat> left = perception::renderChessboards(rig.left, poses, run.pattern, settings, 2 * options.seed);
  const std::vector<cv::Mat> right =
      perception::renderChessboards(rig.right, poses, run.pattern, settings, 2 * options.seed + 1);

  OutputDirectory out = OutputDirectory::create(options.common.out_dir, renderOutputs(options.pairs));
  for (int pair = 0; pair < options.pairs; ++pair) {
    writePng(out, imageName("left", pair), left[static_cast<std::size_t>(pair)]);
    writePng(out, imageName("right", pair), right[static_cast<std::size_t>(pair)]);
  }
  out.writeFile("boards.csv", boardsCsv(poses, rig));
  Summary summary;
  summary["command"] = "render-boards";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["params"] = options.common.params_file.string();
  summary["pattern"] = {{"inner_columns", run.pattern.inner_columns},
                        {"inner_rows", run.pattern.inner_rows},
                        {"square_m", run.pattern.square_m}};
  summary["pairs"] = options.pairs;
  summary["seed"] = options.seed;
  summary["render"] = {{"supersampling", settings.supersampling},
                       {"blur_sigma_px", settings.blur_sigma_px},
                       {"noise_std_grey", settings.noise_std_grey}};
  writeSummary(out, summary);
  out.commit();
  log.info("render-boards: wrote {} ({} image pairs left-NNN.png/right-NNN.png, boards.csv, summary.json) in {:.1f} s",
           out.path().string(), options.pairs, secondsSince(started));
  return kExitOk;
}

}  // namespace

int runRenderBoards(const RenderBoardsOptions& options, const CommandStreams& streams) {
  const Clock::time_point started = Clock::now();
  return runCommand<robot::ParameterError, UsageError>(
      "render-boards", streams, [&options] { return resolveRender(options); },
      [&](const ResolvedRender& run) {
        const std::shared_ptr<spdlog::logger> log = makeCommandLogger("render-boards", streams.err);
        return render(options, run, *log, started);
      });
}

Subcommand addRenderBoardsCommand(CLI::App& parent) {
  CLI::App* command = parent.add_subcommand(
      "render-boards",
      "Render chessboard image pairs as the --params camera rig sees a board at random poses (0.8-2.2 m in front "
      "of the left camera, tilted up to 35 degrees, whole in both images): each pixel traced back through the "
      "camera model with its distortion, 4x4 samples per pixel, blurred and with noise. Writes left-NNN.png, "
      "right-NNN.png, boards.csv (the true board poses) and summary.json into --out, for doggy calibrate-cameras "
      "--left DIR/left- --right DIR/right-.");
  auto options = std::make_shared<RenderBoardsOptions>();
  addCommonOptions(*command, options->common, kRenderBoardsDefaultOutDir);
  addChessboardOptions(*command, options->board, false);
  command->add_option("--pairs", options->pairs, fmt::format("image pairs to render, in [1, {}]; default: 12", kMaxPairs))
      ->type_name("N");
  command->add_option("--seed", options->seed, "seed of the board poses and the image noise; default: 1")
      ->type_name("N")
      ->check(nonNegativeInteger());
  command->footer(
      "The rig is the --params file's cameras section at yaw 0, the bearing at rest; the same options give the "
      "same images.\n"
      "Exit status: 0 rendered; 1 an output could not be written; 2 bad option value or parameter file (one "
      "without a cameras section among them; the message names the file and key; nothing is written) or an "
      "--out that cannot be written.");
  return Subcommand{command, [options](const CommandStreams& streams) { return runRenderBoards(*options, streams); }};
}

}  // namespace doggy::experiments
