#include "camera_calibration_options.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <system_error>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {
namespace {

bool isImageName(const std::filesystem::path& file) {
  std::string extension = file.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension == ".png" || extension == ".jpg" || extension == ".jpeg";
}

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
  std::error_code error;
  std::filesystem::path folder = path;
  std::string prefix;
  if (!std::filesystem::is_directory(path, error)) {
    folder = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
    prefix = path.filename().string();
    if (!std::filesystem::is_directory(folder, error)) {
      throw UsageError(fmt::format("{} {}: neither a folder nor a folder and a file-name prefix", option, path.string()));
    }
  }
  std::vector<std::filesystem::path> images;
  for (const auto& entry : std::filesystem::directory_iterator(folder, error)) {
    const std::string name = entry.path().filename().string();
    if (entry.is_regular_file(error) && isImageName(entry.path()) && name.starts_with(prefix)) {
      images.push_back(entry.path());
    }
  }
  if (error) throw UsageError(fmt::format("{} {}: cannot list the folder: {}", option, folder.string(), error.message()));
  if (images.empty()) throw UsageError(fmt::format("{} {}: no PNG or JPEG images", option, path.string()));
  std::sort(images.begin(), images.end());
  return images;
}

}  // namespace doggy::experiments
