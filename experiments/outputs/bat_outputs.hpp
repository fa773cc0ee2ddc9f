#pragma once
// The result files of a closed-loop run (closed_loop.hpp), shared by `doggy bat` and
// `doggy reproduce`: the trajectory CSV, the solves CSV, the bat plot (thesis Fig. 5.4–5.6) and
// small formatting helpers. The layouts are documented in bat_command.hpp.

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "closed_loop.hpp"
#include "output_directory.hpp"
#include "plot.hpp"

namespace doggy::experiments {

/// Writes the trajectory CSV (one row per sample; see bat_command.hpp) as `name` in `out`.
void writeTrajectory(const OutputDirectory& out, const ClosedLoopResult& result,
                     std::string_view name = "trajectory.csv");

/// Writes the solves CSV (one row per solve; see bat_command.hpp) as `name` in `out`.
void writeSolves(const OutputDirectory& out, const ClosedLoopResult& result,
                 std::string_view name = "solves.csv");

/// The numbers of the bat plot: time, q, θ, dq, dθ (deg, deg/s), commanded u and produced τ_m.
PlotData batPlotData(const ClosedLoopResult& result);

/// The 3×3 bat plot named `name`: title `line1` over the errors at t_d (or the status); a dotted
/// vertical line labelled t_d at each of `hit_times_s`.
PngPlot batPlot(std::string name, const std::string& line1, const std::vector<double>& hit_times_s,
                const ClosedLoopResult& result);

/// "(x, y, z)" with each of scale·v formatted by `format` (e.g. "{:.2f}").
std::string formatTriple(const Eigen::Vector3d& v, double scale, const char* format);

/// "position error (…) mm (|e| = … mm), velocity error (…) m/s (|e| = … m/s)" or "no hit sample".
std::string formatErrors(const ClosedLoopResult& result);

/// [x, y, z]; null for an empty optional.
nlohmann::ordered_json toJson(const Eigen::Vector3d& values);
nlohmann::ordered_json toJson(const std::optional<Eigen::Vector3d>& values);
/// |v|, or null for an empty optional.
nlohmann::ordered_json normJson(const std::optional<Eigen::Vector3d>& values);

/// The policy_guard object of summary.json: refused_policies, kept_policies, hold_pose_entries,
/// samples_holding_pose, first_policy_resolves, first_refusal (null when none was refused).
nlohmann::ordered_json policyGuardJson(const ClosedLoopResult& result);

/// The firmware_report object of summary.json (bat_command.hpp lists its keys).
nlohmann::ordered_json firmwareReportJson(const FirmwareRunReport& report);

}  // namespace doggy::experiments
