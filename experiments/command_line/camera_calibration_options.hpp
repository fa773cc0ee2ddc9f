#pragma once
// What `doggy render-boards` and `doggy calibrate-cameras` share: the chessboard options
// (--pattern COLSxROWS, --square-m) and the image sets of a folder or a folder and a prefix.

#include <filesystem>
#include <string>
#include <vector>

#include "doggy/perception/chessboard.hpp"
#include "doggy/robot/parameters.hpp"

namespace CLI {
class App;
}

namespace doggy::experiments {

struct ChessboardOptions {
  std::string pattern;  ///< "COLSxROWS" inner corners, e.g. "9x6"
  double square_m = 0.0;
};

/// Declares --pattern and --square-m; `required` for real boards (a wrong square scales the
/// baseline), else with the defaults in `options`.
void addChessboardOptions(CLI::App& command, ChessboardOptions& options, bool required);

/// The pattern of the options; throws UsageError naming the option.
perception::ChessboardPattern resolvePattern(const ChessboardOptions& options);

/// The camera rig of a parameter file; throws robot::ParameterError "<file>: cameras: missing
/// key (…)" when the file has none.
const robot::CameraRigParameters& requireRig(const robot::RobotParameters& parameters,
                                             const std::filesystem::path& params_file, const std::string& command);

/// The PNG and JPEG files of `path`, sorted by name: every such file of a folder, or, for
/// DIR/PREFIX, those in DIR whose names start with PREFIX. Throws UsageError naming `path` when it
/// is neither or holds none.
std::vector<std::filesystem::path> listImages(const std::filesystem::path& path, const std::string& option);

}  // namespace doggy::experiments
