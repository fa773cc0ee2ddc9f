#include "camera_calibration_options.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <system_error>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "command.hpp"
#include "common_options.hpp"
#include "recorded_images.hpp"

namespace doggy::experiments {
namespace {

bool parseCount(std::string_view text, int& value) {
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  return error == std::errc() && end == text.data() + text.size() && !text.empty();
}

}  // namespace

void addChessboardOptions(CLI::App& command, ChessboardOptions& options, bool required) {
  const std::string default_pattern = required ? "" : fmt::format("; default: {}", options.pattern);
  const std::string default_square = required ? "" : fmt::format("; default: {}", options.square_m);
  CLI::Option* pattern = command.add_option(
      "--pattern", options.pattern,
      "the board's inner corners, columns x rows (OpenCV's pattern size; one count odd, the other even, so "
      "the corners' order is unambiguous)" + (required ? std::string("; required") : default_pattern));
  pattern->type_name("COLSxROWS");
  CLI::Option* square = command.add_option("--square-m", options.square_m,
                                           "the side of one square, m" +
                                               (required ? std::string("; required") : default_square));
  square->type_name("S")->check(finiteNumber("a number of metres"));
  if (required) {
    pattern->required();
    square->required();
  }
}

perception::ChessboardPattern resolvePattern(const ChessboardOptions& options) {
  perception::ChessboardPattern pattern;
  const std::size_t x = options.pattern.find('x');
  if (x == std::string::npos || !parseCount(std::string_view(options.pattern).substr(0, x), pattern.inner_columns) ||
      !parseCount(std::string_view(options.pattern).substr(x + 1), pattern.inner_rows)) {
    throw UsageError(fmt::format("--pattern: must be COLSxROWS, e.g. 9x6, got '{}'", options.pattern));
  }
  pattern.square_m = options.square_m;
  if (const std::string problem = perception::patternProblem(pattern); !problem.empty()) {
    throw UsageError(fmt::format("{}: {}", problem.find("square") != std::string::npos ? "--square-m" : "--pattern",
                                 problem));
  }
  return pattern;
}

const robot::CameraRigParameters& requireRig(const robot::RobotParameters& parameters,
                                             const std::filesystem::path& params_file, const std::string& command) {
  return parameters.requireCameras(params_file.string(),
                                   fmt::format("doggy {} needs the camera rig; robot/doggy.yaml has one", command));
}

std::vector<std::filesystem::path> listImages(const std::filesystem::path& path, const std::string& option) {
  try {
    return listImageFiles(path, option);
  } catch (const RecordingError& error) {
    throw UsageError(error.what());
  }
}

}  // namespace doggy::experiments
