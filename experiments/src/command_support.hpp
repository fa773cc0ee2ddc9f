#pragma once
// Plumbing the subcommands share: wall-clock timing, the plant-state layout of their CSVs and
// plots, the gnuplot panels of the joint states, the gnuplot warning de-duplicator, and the
// exception-to-exit-status frame every `run…` function uses.

#include <chrono>
#include <exception>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "command.hpp"
#include "doggy/robot/dynamics.hpp"
#include "output_directory.hpp"
#include "plot.hpp"

namespace doggy::experiments {

using Clock = std::chrono::steady_clock;

/// Wall-clock seconds since `start`.
inline double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// A duration for progress lines: "42 s", "3 min 07 s", "2 h 05 min"; "?" when unknown.
std::string durationText(double seconds);

inline constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;
// Links (q1..q3) and motors (θ1..θ3) in the plant's bearing layout, eq. (3.19).
inline constexpr Eigen::Index kLinkQ = robot::BearingModel::kQ + robot::BearingModel::kBearingDof;
inline constexpr Eigen::Index kLinkQd = robot::BearingModel::kQd + robot::BearingModel::kBearingDof;
inline constexpr Eigen::Index kTheta = robot::BearingModel::kTheta;
inline constexpr Eigen::Index kThetad = robot::BearingModel::kThetad;

/// "time_s" and the 16 plant-state columns in the bearing layout (q_b1_rad … dtheta3_rad_per_s).
std::vector<std::string> timeAndPlantStateColumns();

/// The gnuplot panels of link/motor positions and velocities per joint (thesis Fig. 4.8 and
/// 5.4): expects `joint_name`, `joint_color` and `data_file` with columns 1 time, 2-4 q (deg),
/// 5-7 θ (deg), 8-10 dq (deg/s), 11-13 dθ (deg/s).
const std::string& jointStatePanelsGnuplot();

/// gnuplot repeats a warning per panel; one log line with each distinct message is enough.
/// The distinct non-empty lines of `text` (trailing blanks dropped), joined by "; ".
std::string distinctLines(std::string_view text);

namespace detail {

template <typename Fail, typename Body>
int catchAsUsage(const Fail&, Body&& body) {
  return body();
}

template <typename First, typename... Rest, typename Fail, typename Body>
int catchAsUsage(const Fail& fail, Body&& body) {
  try {
    return catchAsUsage<Rest...>(fail, std::forward<Body>(body));
  } catch (const First& error) {
    return fail(error, kExitUsage);
  }
}

}  // namespace detail

/// The frame of every `run…` function: `resolve()` validates (the exception types listed as
/// UsageErrors become one line "doggy <name>: …" and kExitUsage, nothing written); then
/// `run(resolved)` runs, with OutputError and PlotError giving kExitFailure with one line and
/// any other exception "doggy <name>: internal error: …" and kExitFailure.
template <typename... UsageErrors, typename Resolve, typename Run>
int runCommand(std::string_view name, const CommandStreams& streams, Resolve&& resolve, Run&& run) {
  const auto fail = [&streams, name](const std::exception& error, int status) {
    streams.err << "doggy " << name << ": " << error.what() << '\n';
    return status;
  };
  std::optional<decltype(resolve())> resolved;
  if (const int status = detail::catchAsUsage<UsageErrors...>(fail, [&] {
        resolved.emplace(resolve());
        return kExitOk;
      });
      !resolved) {
    return status;
  }
  try {
    return run(*resolved);
  } catch (const OutputError& error) {
    return fail(error, kExitFailure);
  } catch (const PlotError& error) {
    return fail(error, kExitFailure);
  } catch (const std::exception& error) {
    streams.err << "doggy " << name << ": internal error: " << error.what() << '\n';
    return kExitFailure;
  }
}

}  // namespace doggy::experiments
