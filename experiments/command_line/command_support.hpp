#pragma once
// Plumbing the subcommands share: wall-clock timing, the gnuplot warning de-duplicator, and the
// exception-to-exit-status frame every `run…` function uses. (The plant-state layout of the CSVs
// and plots is outputs/plant_state_columns.hpp.)

#include <chrono>
#include <exception>
#include <numbers>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "command.hpp"
#include "output_directory.hpp"
#include "plant_state_columns.hpp"
#include "plot.hpp"

namespace doggy::experiments {

using Clock = std::chrono::steady_clock;

/// Wall-clock seconds since `start`.
inline double secondsSince(Clock::time_point start) {
  return std::chrono::duration<double>(Clock::now() - start).count();
}

/// A duration for progress lines: "42 s", "3 min 07 s", "2 h 05 min"; "?" when unknown.
std::string durationText(double seconds);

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
