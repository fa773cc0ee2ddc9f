#include "reproduce_delay.hpp"

#include <cmath>
#include <optional>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "command_support.hpp"
#include "common_options.hpp"
#include "json_summary.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "task_options.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

/// One closed-loop run of the table.
struct DelayRow {
  int delay_samples = 0;
  bool compensation = false;
  std::string status;
  double position_error_m = std::nan("");
  double velocity_error_mps = std::nan("");
  double ratio_to_zero_delay = std::nan("");  // |Δp| / |Δp| at N = 0
  int solves = 0;
  int missed_periods = 0;
  double solve_time_p50_s = 0.0;
  double solve_time_p99_s = 0.0;
  // With compensation: the largest error of the predicted joint positions and rates against the
  // state the loop then read at k + d, over the solves (0 without a prediction).
  double max_prediction_error_rad = 0.0;
  double max_prediction_error_rad_per_s = 0.0;
};

double normOr(const std::optional<Eigen::Vector3d>& v) { return v ? v->norm() : std::nan(""); }

// How far the model's prediction x̂_{k+d} was from the state of sample k + d: the plant holds the
// pwm over a sample (the back EMF lowers the torque as θ̇ grows), the model the torque.
void measurePrediction(const ClosedLoopResult& result, DelayRow& row) {
  using robot::RigidModel;
  for (const ClosedLoopSolve& solve : result.solves) {
    const auto at = static_cast<std::size_t>(solve.sample + solve.predicted_samples);
    if (solve.predicted_samples == 0 || at >= result.samples.size()) continue;
    const RigidModel::State error = solve.start_state - result.samples[at].controller_state;
    row.max_prediction_error_rad =
        std::max(row.max_prediction_error_rad, error.segment<3>(RigidModel::kQ).cwiseAbs().maxCoeff());
    row.max_prediction_error_rad_per_s =
        std::max(row.max_prediction_error_rad_per_s, error.segment<3>(RigidModel::kQd).cwiseAbs().maxCoeff());
  }
}

DelayRow runOne(const robot::RobotParameters& parameters, const problems::BattingConfig& config,
                const problems::HitTask& task, ClosedLoopSettings settings, int delay_samples, bool compensation) {
  settings.computation_delay_samples = delay_samples;
  settings.delay_compensation = compensation;
  const ClosedLoopResult result = runClosedLoop(parameters, config, task, settings);
  DelayRow row;
  row.delay_samples = delay_samples;
  row.compensation = compensation;
  row.status = result.status();
  row.position_error_m = normOr(result.position_error_m);
  row.velocity_error_mps = normOr(result.velocity_error_mps);
  row.solves = static_cast<int>(result.solves.size());
  row.missed_periods = result.missed_periods;
  row.solve_time_p50_s = result.solve_time_p50_s;
  row.solve_time_p99_s = result.solve_time_p99_s;
  measurePrediction(result, row);
  return row;
}

/// N = 0 … 5 × off, on; the ratios against the zero-delay run (the same for both settings:
/// compensation does nothing at N = 0).
std::vector<DelayRow> runTable(const robot::RobotParameters& parameters, const problems::BattingConfig& config,
                               const problems::HitTask& task, const ClosedLoopSettings& settings,
                               spdlog::logger& log) {
  std::vector<DelayRow> rows;
  for (const bool compensation : {false, true}) {
    for (int n = 0; n <= kMaxReproducedDelaySamples; ++n) {
      rows.push_back(runOne(parameters, config, task, settings, n, compensation));
      log.info("reproduce delay: N = {} ({:.0f} ms), compensation {}: |dp| = {:.3f} mm, |dv| = {:.4f} m/s, "
               "prediction error up to {:.2g} rad, {:.2g} rad/s; {}",
               n, 1e3 * n * parameters.sample_time_s, onOff(compensation), 1e3 * rows.back().position_error_m,
               rows.back().velocity_error_mps, rows.back().max_prediction_error_rad,
               rows.back().max_prediction_error_rad_per_s, rows.back().status);
    }
  }
  for (DelayRow& row : rows) row.ratio_to_zero_delay = row.position_error_m / rows.front().position_error_m;
  return rows;
}

const DelayRow& rowOf(const std::vector<DelayRow>& rows, int delay_samples, bool compensation) {
  for (const DelayRow& row : rows) {
    if (row.delay_samples == delay_samples && row.compensation == compensation) return row;
  }
  throw std::logic_error("reproduce delay: no such row");
}

bool targetMet(const std::vector<DelayRow>& rows, const DelayTarget& target) {
  return rowOf(rows, target.delay_samples, true).ratio_to_zero_delay <= 1.0 + target.max_increase;
}

std::string delayCsv(const std::vector<DelayRow>& rows, double sample_time_s) {
  std::string csv =
      "delay_samples,delay_s,compensation,status,position_error_m,velocity_error_mps,ratio_to_zero_delay,solves,"
      "missed_periods,solve_time_p50_s,solve_time_p99_s,max_prediction_error_rad,max_prediction_error_rad_per_s\n";
  for (const DelayRow& r : rows) {
    csv += fmt::format("{},{:.9g},{},{},{:.9g},{:.9g},{:.9g},{},{},{:.9g},{:.9g},{:.9g},{:.9g}\n", r.delay_samples,
                       r.delay_samples * sample_time_s, onOff(r.compensation), r.status, r.position_error_m,
                       r.velocity_error_mps, r.ratio_to_zero_delay, r.solves, r.missed_periods, r.solve_time_p50_s,
                       r.solve_time_p99_s, r.max_prediction_error_rad, r.max_prediction_error_rad_per_s);
  }
  return csv;
}

std::string targetLine(const std::vector<DelayRow>& rows, const DelayTarget& target, double sample_time_s) {
  const DelayRow& row = rowOf(rows, target.delay_samples, true);
  return fmt::format("- N = {} ({:.0f} ms): |Δp| {:.2f} mm = {:.2f} × the zero-delay {:.2f} mm; target ≤ {:.2f} ×: {}\n",
                     target.delay_samples, 1e3 * sample_time_s * target.delay_samples, 1e3 * row.position_error_m,
                     row.ratio_to_zero_delay, 1e3 * rows.front().position_error_m, 1.0 + target.max_increase,
                     targetMet(rows, target) ? "met" : "missed");
}

std::string delayReport(const std::vector<DelayRow>& rows, const problems::HitTask& task, double sample_time_s) {
  std::string text = fmt::format(
      "# Delay compensation\n\nThe thesis task of Table 5.1 ({}) in MPC with tloc and the full controller model, "
      "the new policy reaching the robot N samples after the state it was solved from was read. Off: the "
      "previous shifted policy runs N samples longer and the new one takes over at its step N (the thesis' "
      "simulations had N = 0). On: the PC predicts the state N samples ahead with its model under the policy "
      "running meanwhile and solves from the prediction (thesis ch. 7). Figures from `doggy reproduce delay`.\n\n"
      "| N | delay / ms | \\|Δp\\| off / mm | \\|Δp\\| on / mm | on ÷ N=0 | \\|Δv\\| off / m s⁻¹ | \\|Δv\\| on / m s⁻¹ "
      "| prediction error of q̇ (on) / rad s⁻¹ |\n|---|---|---|---|---|---|---|---|\n",
      describeTask(problems::Task(task)));
  for (int n = 0; n <= kMaxReproducedDelaySamples; ++n) {
    const DelayRow& off = rowOf(rows, n, false);
    const DelayRow& on = rowOf(rows, n, true);
    text += fmt::format("| {} | {:.0f} | {:.3f} | {:.3f} | {:.2f} | {:.4f} | {:.4f} | {:.2g} |\n", n,
                        1e3 * sample_time_s * n, 1e3 * off.position_error_m, 1e3 * on.position_error_m,
                        on.ratio_to_zero_delay, off.velocity_error_mps, on.velocity_error_mps,
                        on.max_prediction_error_rad_per_s);
  }
  text += "\nTargets (with compensation, |Δp| against N = 0):\n\n";
  for (const DelayTarget& target : kDelayTargets) text += targetLine(rows, target, sample_time_s);
  text += "\n![|Δp| against the delay](delay.png)\n";
  return text;
}

/// "N2-on": the delay and the setting, for a figure's path into summary.json.
std::string rowId(const DelayRow& r) { return fmt::format("N{}-{}", r.delay_samples, onOff(r.compensation)); }

nlohmann::ordered_json rowJson(const DelayRow& r) {
  nlohmann::ordered_json entry;
  entry["id"] = rowId(r);
  entry["delay_samples"] = r.delay_samples;
  entry["compensation"] = r.compensation;
  entry["status"] = r.status;
  entry["position_error_m"] = r.position_error_m;
  entry["velocity_error_mps"] = r.velocity_error_mps;
  entry["ratio_to_zero_delay"] = r.ratio_to_zero_delay;
  entry["solves"] = r.solves;
  entry["missed_periods"] = r.missed_periods;
  entry["solve_time_p50_s"] = r.solve_time_p50_s;
  entry["solve_time_p99_s"] = r.solve_time_p99_s;
  entry["max_prediction_error_rad"] = r.max_prediction_error_rad;
  entry["max_prediction_error_rad_per_s"] = r.max_prediction_error_rad_per_s;
  return entry;
}

nlohmann::ordered_json targetsJson(const std::vector<DelayRow>& rows) {
  nlohmann::ordered_json targets = nlohmann::ordered_json::array();
  for (const DelayTarget& target : kDelayTargets) {
    targets.push_back({{"delay_samples", target.delay_samples},
                       {"max_ratio", 1.0 + target.max_increase},
                       {"ratio", rowOf(rows, target.delay_samples, true).ratio_to_zero_delay},
                       {"met", targetMet(rows, target)}});
  }
  return targets;
}

PlotData delayPlotData(const std::vector<DelayRow>& rows) {
  PlotData data({"delay_samples", "position_error_off_mm", "position_error_on_mm"});
  for (int n = 0; n <= kMaxReproducedDelaySamples; ++n) {
    data.addRow({static_cast<double>(n), 1e3 * rowOf(rows, n, false).position_error_m,
                 1e3 * rowOf(rows, n, true).position_error_m});
  }
  return data;
}

PngPlot delayPlot() {
  PngPlot plot;
  plot.name = "delay";
  plot.width_px = 1100;
  plot.height_px = 650;
  plot.commands =
      "# |dp| at the hit against the computation and transfer delay, without and with compensation.\n"
      "set title 'doggy reproduce delay: the Table 5.1 task, tloc MPC' noenhanced\n"
      "set xlabel 'delay N (samples of 4 ms)'\nset ylabel '|dp| at t_d (mm)'\nset grid\nset key top left\n"
      "set xrange [-0.2:5.2]\nset yrange [0:*]\n"
      "plot data_file using 1:2 with linespoints lw 2 pt 7 title 'compensation off', \\\n"
      "     data_file using 1:3 with linespoints lw 2 pt 5 title 'compensation on'\n";
  return plot;
}

}  // namespace

std::vector<std::string> delayOutputs() {
  std::vector<std::string> names = {"config.yaml", "report.md", "summary.json", "delay.csv"};
  for (std::string& name : plotFileNames("delay")) names.push_back(std::move(name));
  return names;
}

bool reproduceDelay(const robot::RobotParameters& parameters, const problems::BattingConfig& config,
                    const problems::HitTask& task, const ClosedLoopSettings& settings, std::uint64_t seed,
                    const std::string& config_yaml, const std::filesystem::path& out_dir, spdlog::logger& log) {
  const Clock::time_point started = Clock::now();
  OutputDirectory out = OutputDirectory::create(out_dir, delayOutputs());
  out.writeFile("config.yaml", config_yaml);
  const std::vector<DelayRow> rows = runTable(parameters, config, task, settings, log);
  bool ok = true;
  for (const DelayRow& row : rows) ok = ok && row.status == "ok";
  out.writeFile("delay.csv", delayCsv(rows, parameters.sample_time_s));
  out.writeFile("report.md", delayReport(rows, task, parameters.sample_time_s));
  const std::string messages = renderPlot(out, delayPlot(), delayPlotData(rows));
  if (!messages.empty()) log.warn("reproduce delay: gnuplot: {}", distinctLines(messages));

  Summary summary;
  summary["command"] = "reproduce";
  summary["name"] = "delay";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = ok ? "ok" : "failure";
  summary["seed"] = seed;
  nlohmann::ordered_json json_rows = nlohmann::ordered_json::array();
  for (const DelayRow& row : rows) json_rows.push_back(rowJson(row));
  summary["rows"] = std::move(json_rows);
  summary["targets"] = targetsJson(rows);
  summary["wall_time_s"] = secondsSince(started);
  writeSummary(out, summary);
  out.commit();
  for (const DelayTarget& target : kDelayTargets) {
    const std::string line = targetLine(rows, target, parameters.sample_time_s);
    log.info("reproduce delay: {}", line.substr(2, line.size() - 3));  // without "- " and the newline
  }
  return ok;
}

}  // namespace doggy::experiments
