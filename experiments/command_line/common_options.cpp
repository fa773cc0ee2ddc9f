#include "common_options.hpp"

#include <charconv>
#include <cstdint>
#include <limits>
#include <string>
#include <system_error>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "doggy/ball/ball_parameters.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/csv_text.hpp"

namespace doggy::experiments {
namespace {

std::string joinChoices(const std::vector<std::string>& choices, const char* separator) {
  std::string joined;
  for (const std::string& choice : choices) {
    if (!joined.empty()) joined += separator;
    joined += choice;
  }
  return joined;
}

/// A validator whose message names the allowed values ("must be rigid or bearing, got 'x'"),
/// clearer than CLI11's IsMember text.
CLI::Validator oneOf(const std::vector<std::string>& choices) {
  return CLI::Validator(
      [choices](std::string& value) -> std::string {
        for (const std::string& choice : choices) {
          if (value == choice) return {};
        }
        std::string allowed;
        for (std::size_t i = 0; i < choices.size(); ++i) {
          if (i > 0) allowed += (i + 1 == choices.size()) ? " or " : ", ";
          allowed += choices[i];
        }
        return fmt::format("must be {}, got '{}'", allowed, value);
      },
      // No description: the option's type name already lists the choices in --help.
      "");
}

}  // namespace

void addBallOption(CLI::App& command, std::filesystem::path& ball_file) {
  command
      .add_option("--ball", ball_file,
                  fmt::format("ball file (ball, impact, throws, hitting); default: {}", ball::defaultBallFile().string()))
      ->type_name("FILE");
}

void addBattingConfigOption(CLI::App& command, std::filesystem::path& config_file, const std::string& use) {
  command
      .add_option("--config", config_file,
                  fmt::format("batting config ({}); default: {}", use, problems::defaultBattingConfigFile().string()))
      ->type_name("FILE");
}

void addParamsOption(CLI::App& command, std::filesystem::path& params_file) {
  params_file = robot::defaultParameterFile();
  command
      .add_option("--params", params_file,
                  fmt::format("robot parameter file (YAML in the robot/doggy.yaml layout, SI "
                              "units); default: {}",
                              robot::defaultParameterFile().string()))
      ->type_name("FILE");
}

void addCommonOptions(CLI::App& command, CommonOptions& options,
                      const std::filesystem::path& default_out_dir) {
  options.out_dir = default_out_dir;
  addParamsOption(command, options.params_file);
  command
      .add_option("--out", options.out_dir,
                  fmt::format("output folder, created if missing; the files this command writes "
                              "are replaced, others are left alone; default: {}",
                              default_out_dir.string()))
      ->type_name("DIR");
}

robot::RobotParameters loadCommonParameters(const CommonOptions& options) {
  return robot::loadParameters(options.params_file);
}

CLI::Option* addOnOffOption(CLI::App& command, const std::string& name, bool& value,
                            const std::string& help) {
  return command
      .add_option_function<std::string>(
          name, [&value](const std::string& text) { value = (text == "on"); }, help)
      ->check(oneOf({"on", "off"}))
      ->type_name("on|off");
}

CLI::Option* addChoiceOption(CLI::App& command, const std::string& name, std::string& value,
                             const std::vector<std::string>& choices, const std::string& help) {
  return command.add_option(name, value, help)
      ->check(oneOf(choices))
      ->type_name(joinChoices(choices, "|"));
}

CLI::Validator nonNegativeInteger(std::uint64_t maximum) {
  return CLI::Validator(
      [maximum](std::string& value) -> std::string {
        const auto refuse = [&] {
          return fmt::format("must be a non-negative integer in [0, {}], got '{}'", maximum, value);
        };
        if (value.empty() || value.find_first_not_of("0123456789") != std::string::npos) return refuse();
        // Checked here because CLI11 clamps a value past the type's range to its maximum (so two
        // seeds would give one run) and reads a leading zero as octal ("010" as 8).
        if (value.size() > 1 && value.front() == '0') {
          return fmt::format("must be a non-negative integer in [0, {}] without leading zeros, got '{}'",
                             maximum, value);
        }
        std::uint64_t number = 0;
        const char* end = value.data() + value.size();
        const auto [stop, error] = std::from_chars(value.data(), end, number);
        if (error != std::errc() || stop != end || number > maximum) return refuse();
        return {};
      },
      "");
}

CLI::Validator finiteNumber(const std::string& what) {
  return CLI::Validator(
      [what](std::string& value) -> std::string {
        double number = 0.0;
        if (csv::parseFiniteNumber(value, number)) return fmt::format("must be {}, got '{}'", what, value);
        return {};
      },
      "");
}

const char* onOff(bool value) { return value ? "on" : "off"; }

}  // namespace doggy::experiments
