#pragma once
// Options every subcommand takes (--params, --out) and small helpers that declare options the
// same way everywhere (on|off switches, fixed choices), so `doggy <cmd> --help` reads alike.

#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "doggy/robot/parameters.hpp"

namespace CLI {
class App;
class Option;
class Validator;
}  // namespace CLI

namespace doggy::experiments {

struct CommonOptions {
  /// Robot parameter file (robot/doggy.yaml format); defaults to the shipped one.
  std::filesystem::path params_file = robot::defaultParameterFile();
  /// Folder the subcommand writes its results into (created if missing; files in it are
  /// replaced, other files are left alone).
  std::filesystem::path out_dir;
};

/// Declares --params FILE and --out DIR on `command`. `default_out_dir` is the subcommand's
/// default output folder, e.g. "doggy-out/simulate" (relative to the working directory).
void addCommonOptions(CLI::App& command, CommonOptions& options,
                      const std::filesystem::path& default_out_dir);

/// Declares --params FILE alone, for a subcommand without an output folder (doggy sweep).
void addParamsOption(CLI::App& command, std::filesystem::path& params_file);

/// Declares --ball FILE (the ball file of robot/ball) with its default, for the ball commands.
void addBallOption(CLI::App& command, std::filesystem::path& ball_file);

/// Declares --config FILE (a batting config, problems/batting.yaml's layout) with its default;
/// `use` says what the command takes from it, e.g. "horizon, cost weights".
void addBattingConfigOption(CLI::App& command, std::filesystem::path& config_file, const std::string& use);

/// Loads --params. Throws robot::ParameterError (one line naming the file and key).
robot::RobotParameters loadCommonParameters(const CommonOptions& options);

/// Declares `--name on|off` bound to `value` (which holds the default). `help` should end with
/// the default, e.g. "... (default: on)".
CLI::Option* addOnOffOption(CLI::App& command, const std::string& name, bool& value,
                            const std::string& help);

/// Declares `--name A|B|…` bound to the string `value`, accepting only `choices`.
CLI::Option* addChoiceOption(CLI::App& command, const std::string& name, std::string& value,
                             const std::vector<std::string>& choices, const std::string& help);

/// A check accepting only non-negative decimal integers up to `maximum` ("must be a non-negative
/// integer in [0, 18446744073709551615], got 'x'"), for --seed and sample counts. A value out of
/// range is refused, never clamped, and so is a leading zero (which CLI11 would read as octal:
/// "010" as 8). An option of a narrower type than std::uint64_t should pass its type's maximum.
CLI::Validator nonNegativeInteger(std::uint64_t maximum = std::numeric_limits<std::uint64_t>::max());

/// A check accepting exactly one finite decimal number ("must be <what>, got ''"), for
/// double-valued options: CLI11 alone reads an empty value as 0.
CLI::Validator finiteNumber(const std::string& what = "a finite number");

/// The most worker threads an option (--jobs, --threads) may ask for: beyond the cores they only
/// cost memory (doggy calibrate --threads 100000 took 5.1 GB).
inline constexpr int kMaxJobs = 256;

/// "on" or "off".
const char* onOff(bool value);

}  // namespace doggy::experiments
