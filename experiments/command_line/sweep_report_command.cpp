#include "sweep_report_command.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bench_run.hpp"
#include "command_support.hpp"
#include "csv_writer.hpp"
#include "json_summary.hpp"
#include "logging.hpp"
#include "output_directory.hpp"
#include "plot.hpp"
#include "sweep_store.hpp"
#include "version.hpp"

namespace doggy::experiments {
namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr std::size_t kMaxValueBins = 10;  // up to this many distinct values: one bin each
constexpr std::size_t kEqualBins = 8;

struct ReportOptions {
  std::filesystem::path db_file;
  std::filesystem::path out_dir;
};

struct Evaluation {
  SweepRow row;
  nlohmann::json settings;
  nlohmann::json metrics;
};

struct ResolvedReport {
  std::vector<Evaluation> evaluations;
  nlohmann::json sweep;  // meta "sweep": the description
};

double metric(const nlohmann::json& metrics, const char* name) {
  const auto found = metrics.find(name);
  return found != metrics.end() && found->is_number() ? found->get<double>() : kNan;
}

/// One configuration: the settings without the task, with its figures over the tasks.
struct Configuration {
  nlohmann::json settings;  // without "task"
  int tasks = 0;
  int successes = 0;
  std::vector<double> errors_m, rms_torques_Nm;
  double torque_over_limit_Nm = 0.0;
  double joint_violation_rad = 0.0;

  double error() const { return percentile(errors_m, 0.5); }
  double torque() const { return percentile(rms_torques_Nm, 0.5); }

  nlohmann::ordered_json json() const {
    const auto number = [](double v) { return std::isfinite(v) ? nlohmann::ordered_json(v) : nlohmann::ordered_json(nullptr); };
    return {{"parameters", settings.value("parameters", nlohmann::json::object())},
            {"plant", settings.value("plant", "")},
            {"solver", settings.value("solver", "")},
            {"tasks", tasks},
            {"successes", successes},
            {"median_position_error_m", number(error())},
            {"median_rms_torque_command_Nm", number(torque())},
            {"max_torque_over_limit_Nm", number(torque_over_limit_Nm)},
            {"max_joint_limit_violation_rad", number(joint_violation_rad)}};
  }
};

std::vector<Configuration> configurations(const std::vector<Evaluation>& evaluations) {
  std::map<std::string, Configuration> by_settings;
  for (const Evaluation& e : evaluations) {
    nlohmann::json settings = e.settings;
    settings.erase("task");
    Configuration& c = by_settings[settings.dump()];
    c.settings = std::move(settings);
    ++c.tasks;
    const double error = metric(e.metrics, "position_error_m");
    if (e.row.status == "ok" && std::isfinite(error)) {
      ++c.successes;
      c.errors_m.push_back(error);
      const double torque = metric(e.metrics, "rms_torque_command_Nm");
      if (std::isfinite(torque)) c.rms_torques_Nm.push_back(torque);
    }
    const double over = metric(e.metrics, "plant_max_torque_over_limit_Nm");
    const double joint = metric(e.metrics, "plant_max_joint_limit_violation_rad");
    if (std::isfinite(over)) c.torque_over_limit_Nm = std::max(c.torque_over_limit_Nm, over);
    if (std::isfinite(joint)) c.joint_violation_rad = std::max(c.joint_violation_rad, joint);
  }
  std::vector<Configuration> list;
  for (auto& [key, c] : by_settings) list.push_back(std::move(c));
  return list;
}

/// Indices of the configurations on the Pareto front of (x, error), both minimised, by
/// increasing x; configurations without both figures are left out.
std::vector<std::size_t> paretoFront(const std::vector<Configuration>& list, double (*x_of)(const Configuration&)) {
  std::vector<std::size_t> candidates;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (std::isfinite(x_of(list[i])) && std::isfinite(list[i].error())) candidates.push_back(i);
  }
  std::sort(candidates.begin(), candidates.end(), [&](std::size_t a, std::size_t b) {
    const double xa = x_of(list[a]), xb = x_of(list[b]);
    return xa != xb ? xa < xb : list[a].error() < list[b].error();
  });
  std::vector<std::size_t> front;
  double best = std::numeric_limits<double>::infinity();
  for (const std::size_t i : candidates) {
    if (list[i].error() < best) {
      front.push_back(i);
      best = list[i].error();
    }
  }
  return front;
}

double torqueOf(const Configuration& c) { return c.torque(); }
double torqueOverOf(const Configuration& c) { return c.torque_over_limit_Nm; }
double jointViolationOf(const Configuration& c) { return c.joint_violation_rad; }

/// Average ranks (ties share their mean rank).
std::vector<double> ranks(const std::vector<double>& values) {
  std::vector<std::size_t> order(values.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&values](std::size_t a, std::size_t b) { return values[a] < values[b]; });
  std::vector<double> rank(values.size());
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    while (j + 1 < order.size() && values[order[j + 1]] == values[order[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) rank[order[k]] = 0.5 * static_cast<double>(i + j);
    i = j + 1;
  }
  return rank;
}

/// Spearman's rank correlation; NaN when either side is constant or there are < 3 values.
double spearman(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() < 3) return kNan;
  const std::vector<double> rx = ranks(x), ry = ranks(y);
  const double n = static_cast<double>(x.size());
  const double mean = 0.5 * (n - 1.0);
  double sxy = 0.0, sxx = 0.0, syy = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxy += (rx[i] - mean) * (ry[i] - mean);
    sxx += (rx[i] - mean) * (rx[i] - mean);
    syy += (ry[i] - mean) * (ry[i] - mean);
  }
  return sxx > 0.0 && syy > 0.0 ? sxy / std::sqrt(sxx * syy) : kNan;
}

/// What the sensitivities are of: a figure of each evaluation (NaN: left out), and how the
/// report shows it.
struct SensitivityMetric {
  double (*of)(const Evaluation&);
  const char* json_key;     ///< a bin's median in summary.json
  const char* column;       ///< sensitivity.dat's column suffixes: the evaluations', the bins'
  const char* bin_column;
  const char* axis_label;   ///< the y axis
  const char* title;        ///< "the hit error"
  double plot_scale;        ///< SI value → the plotted unit
  bool log_axis;
  const char* y_range = "";  ///< gnuplot's, for a bounded figure
};

/// Bench: |Δp| at t_d of a successful evaluation.
double benchErrorOf(const Evaluation& e) {
  const double error = metric(e.metrics, "position_error_m");
  return e.row.status == "ok" ? error : kNan;
}
constexpr SensitivityMetric kBenchSensitivity{
    benchErrorOf, "median_position_error_m", "_position_error_mm", "_bin_median_error_mm", "|dp| at t_d (mm)",
    "the hit error", 1e3, true};
/// Game: the hit rate of a game (of its reachable throws).
double gameHitRateOf(const Evaluation& e) { return metric(e.metrics, "hit_rate"); }
/// Game: the median landing error of its hits' rebounds.
double gameLandingOf(const Evaluation& e) { return metric(e.metrics, "median_landing_error_m"); }
constexpr SensitivityMetric kGameLandingSensitivity{
    gameLandingOf, "median_landing_error_m", "_landing_error_m", "_bin_median_landing_error_m",
    "median landing error (m)", "the landing error", 1.0, false};
constexpr SensitivityMetric kGameSensitivity{
    gameHitRateOf, "median_hit_rate", "_hit_rate", "_bin_median_hit_rate", "hit rate of the reachable throws",
    "the hit rate", 1.0, false, "set yrange [0:1.05]\n"};

/// One swept parameter: its values and the metric over the evaluations that have both.
struct Sensitivity {
  std::string name;
  bool log_scale = false;
  std::vector<std::string> categories;  // shape names (values are their indices)
  std::vector<double> values, metric_values;
  struct Bin {
    double value;
    int evaluations;
    double median_metric;
  };
  std::vector<Bin> bins;
  double correlation = kNan;
};

std::vector<Sensitivity> sensitivities(const ResolvedReport& report, const SensitivityMetric& metric_of) {
  std::vector<Sensitivity> list;
  for (const nlohmann::json& p : report.sweep.value("parameters", nlohmann::json::array())) {
    Sensitivity s;
    s.name = p.value("name", "");
    s.log_scale = p.value("scale", "linear") == "log";
    for (const nlohmann::json& v : p.value("values", nlohmann::json::array())) {
      if (v.is_string()) s.categories.push_back(v.get<std::string>());
    }
    for (const Evaluation& e : report.evaluations) {
      const double error = metric_of.of(e);
      if (!std::isfinite(error)) continue;
      const nlohmann::json value = e.settings["parameters"].value(s.name, nlohmann::json());
      double x = kNan;
      if (value.is_number()) x = value.get<double>();
      if (value.is_string()) {
        const auto found = std::find(s.categories.begin(), s.categories.end(), value.get<std::string>());
        x = static_cast<double>(found - s.categories.begin());
      }
      if (!std::isfinite(x)) continue;
      s.values.push_back(x);
      s.metric_values.push_back(error);
    }
    s.correlation = spearman(s.values, s.metric_values);
    const std::set<double> distinct(s.values.begin(), s.values.end());
    if (!distinct.empty()) {
      std::vector<std::pair<double, double>> edges;  // [low, high] per bin
      if (distinct.size() <= kMaxValueBins) {
        for (const double v : distinct) edges.emplace_back(v, v);
      } else {
        const bool log = s.log_scale && *distinct.begin() > 0.0;
        const double low = log ? std::log(*distinct.begin()) : *distinct.begin();
        const double high = log ? std::log(*distinct.rbegin()) : *distinct.rbegin();
        for (std::size_t b = 0; b < kEqualBins; ++b) {
          const double a = low + (high - low) * static_cast<double>(b) / kEqualBins;
          const double z = low + (high - low) * static_cast<double>(b + 1) / kEqualBins;
          edges.emplace_back(log ? std::exp(a) : a, log ? std::exp(z) : z);
        }
      }
      for (std::size_t b = 0; b < edges.size(); ++b) {
        std::vector<double> in_bin, at;
        for (std::size_t i = 0; i < s.values.size(); ++i) {
          const bool last = b + 1 == edges.size();
          if (s.values[i] >= edges[b].first && (s.values[i] < edges[b].second || (last && s.values[i] <= edges[b].second) ||
                                                edges[b].first == edges[b].second)) {
            if (edges[b].first == edges[b].second && s.values[i] != edges[b].first) continue;
            in_bin.push_back(s.metric_values[i]);
            at.push_back(s.values[i]);
          }
        }
        if (!in_bin.empty()) {
          s.bins.push_back({percentile(at, 0.5), static_cast<int>(in_bin.size()), percentile(in_bin, 0.5)});
        }
      }
    }
    list.push_back(std::move(s));
  }
  return list;
}

// --- files ------------------------------------------------------------------------------------

void flatten(const nlohmann::json& value, const std::string& name, std::map<std::string, nlohmann::json>& out) {
  if (value.is_object()) {
    for (const auto& [key, item] : value.items()) flatten(item, name + "." + key, out);
  } else if (value.is_array()) {
    for (std::size_t i = 0; i < value.size(); ++i) flatten(value[i], fmt::format("{}[{}]", name, i), out);
  } else {
    out[name] = value;
  }
}

std::string csvText(std::string text) {
  for (char& c : text) {
    if (c == ',') c = ';';
    if (c == '\n' || c == '\r' || c == '"') c = ' ';
  }
  return text;
}

void writeEvaluationsCsv(const OutputDirectory& out, const std::vector<Evaluation>& evaluations) {
  std::vector<std::map<std::string, nlohmann::json>> flat(evaluations.size());
  std::set<std::string> settings_columns, metrics_columns;
  for (std::size_t i = 0; i < evaluations.size(); ++i) {
    std::map<std::string, nlohmann::json> settings, metrics;
    flatten(evaluations[i].settings, "settings", settings);
    flatten(evaluations[i].metrics, "metrics", metrics);
    for (const auto& [name, value] : settings) settings_columns.insert(name);
    for (const auto& [name, value] : metrics) metrics_columns.insert(name);
    flat[i] = std::move(settings);
    flat[i].merge(metrics);
  }
  std::vector<std::string> columns = {"key", "status", "wall_time_s", "finished_utc"};
  columns.insert(columns.end(), settings_columns.begin(), settings_columns.end());
  columns.insert(columns.end(), metrics_columns.begin(), metrics_columns.end());
  AtomicFile file = out.open("evaluations.csv");
  CsvWriter csv(file, columns);
  for (std::size_t i = 0; i < evaluations.size(); ++i) {
    const SweepRow& row = evaluations[i].row;
    csv.addText(csvText(row.key)).addText(csvText(row.status)).add(row.wall_time_s).addText(csvText(row.finished_utc));
    for (std::size_t c = 4; c < columns.size(); ++c) {
      const auto found = flat[i].find(columns[c]);
      if (found == flat[i].end() || found->second.is_null()) {
        csv.addText("nan");
      } else if (found->second.is_boolean()) {
        csv.add(std::int64_t{found->second.get<bool>() ? 1 : 0});
      } else if (found->second.is_number_integer()) {
        csv.add(found->second.get<std::int64_t>());
      } else if (found->second.is_number()) {
        csv.add(found->second.get<double>());
      } else {
        csv.addText(csvText(found->second.get<std::string>()));
      }
    }
    csv.endRow();
  }
  file.commit();
}

void renderLogged(const OutputDirectory& out, const PngPlot& plot, const PlotData& data, spdlog::logger& log) {
  const std::string messages = renderPlot(out, plot, data);
  if (!messages.empty()) log.warn("sweep report: gnuplot ({}): {}", plot.name, distinctLines(messages));
}

/// The x axis of a trade-off panel over `values` (≥ 0, one per configuration) in column `column`:
/// logarithmic when the positive values span more than two decades (one runaway configuration
/// at 10⁷ N m made a linear axis unreadable), with zeros drawn at a floor a decade below the
/// smallest positive value and said so in the label; linear otherwise. Sets `using_x` to the
/// gnuplot column expression.
std::string panelAxis(const std::vector<double>& values, int column, const std::string& label, std::string& using_x) {
  double smallest = std::numeric_limits<double>::infinity(), largest = 0.0;
  for (const double v : values) {
    if (std::isfinite(v) && v > 0.0) {
      smallest = std::min(smallest, v);
      largest = std::max(largest, v);
    }
  }
  if (!(largest > 100.0 * smallest)) {
    using_x = fmt::format("{}", column);
    return fmt::format("unset logscale x\nset xlabel \"{}\" noenhanced\n", label);
  }
  const double floor = smallest / 10.0;
  using_x = fmt::format("(${0} > 0 ? ${0} : {1:.6g})", column, floor);
  return fmt::format("set logscale x\nset xlabel \"{} (log; 0 drawn at {:.3g})\" noenhanced\n", label, floor);
}

void writeTradeoffPlot(const OutputDirectory& out, const std::vector<Configuration>& list,
                       const std::vector<std::vector<std::size_t>>& fronts, spdlog::logger& log) {
  PlotData data({"position_error_mm", "rms_torque_Nm", "torque_over_limit_Nm", "joint_limit_violation_rad",
                 "on_front_rms_torque", "on_front_torque_over_limit", "on_front_joint_limit_violation"});
  std::vector<std::vector<double>> columns(3);
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (!std::isfinite(list[i].error())) continue;
    const auto on = [&](std::size_t f) {
      return std::find(fronts[f].begin(), fronts[f].end(), i) != fronts[f].end() ? 1.0 : 0.0;
    };
    data.addRow({1e3 * list[i].error(), list[i].torque(), list[i].torque_over_limit_Nm, list[i].joint_violation_rad, on(0),
                 on(1), on(2)});
    columns[0].push_back(list[i].torque());
    columns[1].push_back(list[i].torque_over_limit_Nm);
    columns[2].push_back(list[i].joint_violation_rad);
  }
  const char* const titles[3] = {"torque use", "torque over its limit", "joint limits"};
  const char* const labels[3] = {"median RMS commanded torque (N m)", "max commanded torque over τ_lim (N m)",
                                 "max joint-limit violation (rad)"};
  std::string panels;
  for (int panel = 0; panel < 3; ++panel) {
    std::string using_x;
    panels += fmt::format("set title \"{}\"\n", titles[panel]);
    panels += panelAxis(columns[static_cast<std::size_t>(panel)], panel + 2, labels[panel], using_x);
    panels += fmt::format(
        "plot data_file using {0}:1 with points pt 7 ps 0.6 lc rgb \"gray40\" title \"configurations\", \\\n"
        "     '' using {0}:(${1} > 0 ? $1 : NaN) with points pt 6 ps 2 lw 2 lc rgb \"red\" title \"Pareto front\"\n",
        using_x, panel + 5);
  }
  PngPlot plot;
  plot.name = "tradeoffs";
  plot.width_px = 1800;
  plot.height_px = 650;
  plot.commands = R"gp(# Per configuration (design point x plant x solver, over its tasks): columns of tradeoffs.dat:
# 1 median |dp| at t_d (mm), 2 median RMS commanded torque (N m), 3 max commanded torque over
# tau_lim (N m), 4 max joint-limit violation (rad), 5-7 on the Pareto front of panel 1-3 (1/0).
# An x axis is logarithmic where its values span more than two decades (zeros drawn at a floor).
set multiplot layout 1,3 title "doggy sweep report: hit error against torque use and constraint violations" font ",12"
set grid
set logscale y
set ylabel "median |dp| at t_d (mm)"
set key top right
)gp" + panels + "unset multiplot\n";
  if (data.rows() == 0) {
    log.warn("sweep report: no configuration has a successful evaluation, so tradeoffs.png is not drawn");
    return;
  }
  renderLogged(out, plot, data, log);
}

void writeSensitivityPlot(const OutputDirectory& out, const std::vector<Sensitivity>& list,
                          const SensitivityMetric& metric_of, spdlog::logger& log) {
  std::vector<std::string> columns;
  std::size_t rows = 0;
  for (const Sensitivity& s : list) {
    for (const char* suffix : {"_value", metric_of.column, "_bin_value", metric_of.bin_column}) {
      columns.push_back(s.name + suffix);
    }
    rows = std::max(rows, s.values.size());
  }
  if (list.empty() || rows == 0) {
    log.warn("sweep report: no swept parameter with a successful evaluation, so sensitivity.png is not drawn");
    return;
  }
  PlotData data(columns);
  std::vector<double> row;
  for (std::size_t i = 0; i < rows; ++i) {
    row.clear();
    for (const Sensitivity& s : list) {
      row.push_back(i < s.values.size() ? s.values[i] : kNan);
      row.push_back(i < s.values.size() ? metric_of.plot_scale * s.metric_values[i] : kNan);
      row.push_back(i < s.bins.size() ? s.bins[i].value : kNan);
      row.push_back(i < s.bins.size() ? metric_of.plot_scale * s.bins[i].median_metric : kNan);
    }
    data.addRow(row);
  }
  const std::size_t panels = list.size();
  const std::size_t across = std::min<std::size_t>(panels, 3);
  const std::size_t down = (panels + across - 1) / across;
  std::string commands = fmt::format(
      "# {0} of every evaluation that has it against each swept parameter, and the median per bin.\n"
      "# Columns of sensitivity.dat, per parameter j (1-based, in the sweep's order): 4j-3 its value, 4j-2 {0},\n"
      "# 4j-1 the bin's median value, 4j the bin's median {0}; nan past the last.\n"
      "set multiplot layout {1},{2} title \"doggy sweep report: sensitivity of {3}\" font \",12\"\n"
      "set grid\n{4}{5}set ylabel \"{0}\"\nset key top right\n",
      metric_of.axis_label, down, across, metric_of.title, metric_of.log_axis ? "set logscale y\n" : "unset logscale y\n",
      metric_of.y_range);
  for (std::size_t j = 0; j < panels; ++j) {
    const Sensitivity& s = list[j];
    const std::size_t c = 4 * j + 1;
    commands += fmt::format("set title {} noenhanced\nset xlabel {} noenhanced\n", gnuplotString(s.name),
                            gnuplotString(s.name + (s.log_scale ? " (log scale)" : "")));
    commands += s.log_scale ? "set logscale x\n" : "unset logscale x\n";
    if (!s.categories.empty()) {
      std::string tics;
      for (std::size_t k = 0; k < s.categories.size(); ++k) {
        tics += fmt::format("{}{} {}", k == 0 ? "" : ", ", gnuplotString(s.categories[k]), k);
      }
      commands += fmt::format("set xtics ({})\nset xrange [-0.5:{}]\n", tics, static_cast<double>(s.categories.size()) - 0.5);
    } else {
      commands += "set xtics autofreq\nset autoscale x\n";
    }
    commands += fmt::format(
        "plot data_file using {}:{} with points pt 7 ps 0.5 lc rgb \"gray40\" title \"evaluations\", \\\n"
        "     '' using {}:{} with linespoints lw 2 pt 5 lc rgb \"blue\" title \"median per bin\"\n",
        c, c + 1, c + 2, c + 3);
  }
  commands += "unset multiplot\n";
  PngPlot plot;
  plot.name = "sensitivity";
  plot.width_px = static_cast<int>(600 * across);
  plot.height_px = static_cast<int>(450 * down + 60);
  plot.commands = std::move(commands);
  renderLogged(out, plot, data, log);
}

std::string parametersText(const nlohmann::json& parameters) {
  std::string text;
  for (const auto& [name, value] : parameters.items()) {
    text += fmt::format("{}{} = {}", text.empty() ? "" : ", ", name, value.is_string() ? value.get<std::string>() : value.dump());
  }
  return text.empty() ? "(the base config)" : text;
}

std::string mm(double metres) { return std::isfinite(metres) ? fmt::format("{:.3g}", 1e3 * metres) : "–"; }
std::string figure(double value) { return std::isfinite(value) ? fmt::format("{:.3g}", value) : "–"; }

/// What the report says, computed once for summary.json and report.md.
struct ReportFigures {
  std::vector<Configuration> list;
  /// The Pareto fronts of |Δp| against the RMS torque, the torque over τ_lim, the joint violation.
  std::vector<std::vector<std::size_t>> fronts;
  std::vector<Sensitivity> sensitivity;
  std::map<std::string, int> statuses;
  int successes = 0;
  std::size_t best = 0;  ///< the configuration with the lowest median |Δp|; list.size() for none
};

ReportFigures reportFigures(const ResolvedReport& run) {
  ReportFigures f;
  f.list = configurations(run.evaluations);
  f.fronts = {paretoFront(f.list, torqueOf), paretoFront(f.list, torqueOverOf), paretoFront(f.list, jointViolationOf)};
  f.sensitivity = sensitivities(run, kBenchSensitivity);
  for (const Evaluation& e : run.evaluations) {
    ++f.statuses[e.row.status];
    f.successes += e.row.status == "ok" ? 1 : 0;
  }
  f.best = f.list.size();
  for (std::size_t i = 0; i < f.list.size(); ++i) {
    if (std::isfinite(f.list[i].error()) && (f.best == f.list.size() || f.list[i].error() < f.list[f.best].error())) {
      f.best = i;
    }
  }
  return f;
}

nlohmann::ordered_json sensitivityJson(const std::vector<Sensitivity>& sensitivity, const SensitivityMetric& metric_of) {
  nlohmann::ordered_json sensitivity_json = nlohmann::ordered_json::object();
  for (const Sensitivity& s : sensitivity) {
    nlohmann::ordered_json bins = nlohmann::ordered_json::array();
    for (const Sensitivity::Bin& b : s.bins) {
      nlohmann::ordered_json value = s.categories.empty() ? nlohmann::ordered_json(b.value)
                                                           : nlohmann::ordered_json(s.categories[static_cast<std::size_t>(b.value)]);
      bins.push_back({{"value", value}, {"evaluations", b.evaluations}, {metric_of.json_key, b.median_metric}});
    }
    sensitivity_json[s.name] = {{"spearman_rank_correlation", std::isfinite(s.correlation) ? nlohmann::ordered_json(s.correlation)
                                                                                            : nlohmann::ordered_json(nullptr)},
                                {"bins", std::move(bins)}};
  }
  return sensitivity_json;
}

Summary reportSummary(const ReportOptions& options, const ResolvedReport& run, const ReportFigures& f) {
  Summary summary;
  summary["command"] = "sweep report";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = "ok";
  summary["database"] = std::filesystem::absolute(options.db_file).string();
  summary["evaluations"] = run.evaluations.size();
  summary["successful_evaluations"] = f.successes;
  summary["statuses"] = f.statuses;
  summary["configurations"] = f.list.size();
  std::vector<std::string> names;
  for (const Sensitivity& s : f.sensitivity) names.push_back(s.name);
  summary["swept_parameters"] = names;
  summary["best"] = f.best < f.list.size() ? f.list[f.best].json() : nlohmann::ordered_json(nullptr);
  nlohmann::ordered_json pareto;
  const char* front_names[] = {"rms_torque", "torque_over_limit", "joint_limit_violation"};
  for (std::size_t i = 0; i < f.fronts.size(); ++i) {
    nlohmann::ordered_json entries = nlohmann::ordered_json::array();
    for (const std::size_t c : f.fronts[i]) entries.push_back(f.list[c].json());
    pareto[front_names[i]] = std::move(entries);
  }
  summary["pareto"] = std::move(pareto);
  summary["sensitivity"] = sensitivityJson(f.sensitivity, kBenchSensitivity);
  return summary;
}

std::string reportMarkdown(const ReportOptions& options, const ResolvedReport& run, const ReportFigures& f) {
  std::string md = fmt::format(
      "# doggy sweep report\n\n"
      "Database {}: {} evaluations, {} successful, in {} configurations (design point × plant × solver; the figures of "
      "a configuration are over its tasks: median |Δp| at t_d and median RMS commanded torque over the successful "
      "ones, the largest torque over τ_lim and joint-limit violation). doggy {}.\n\n",
      std::filesystem::absolute(options.db_file).string(), run.evaluations.size(), f.successes, f.list.size(),
      doggyVersion());
  md += "Statuses:";
  for (const auto& [status, count] : f.statuses) md += fmt::format(" {} × {};", count, status);
  md += "\n\n";
  if (f.best < f.list.size()) {
    const Configuration& c = f.list[f.best];
    md += fmt::format("Lowest median hit error: {} mm with {} ({} plant, {}; {}/{} tasks succeeded).\n\n", mm(c.error()),
                      parametersText(c.settings["parameters"]), c.settings.value("plant", ""),
                      c.settings.value("solver", ""), c.successes, c.tasks);
  }
  md += "## Pareto set: hit error against torque use\n\nNo other configuration has both a lower median |Δp| and a "
        "lower median RMS commanded torque (tradeoffs.png, left; summary.json `pareto` also has the fronts against "
        "the torque over τ_lim and the joint-limit violation).\n\n"
        "| median \\|Δp\\| (mm) | median RMS torque (N m) | torque over τ_lim (N m) | joint violation (rad) | "
        "successes | plant | solver | parameters |\n|---|---|---|---|---|---|---|---|\n";
  for (const std::size_t i : f.fronts[0]) {
    const Configuration& c = f.list[i];
    md += fmt::format("| {} | {} | {} | {} | {}/{} | {} | {} | {} |\n", mm(c.error()), figure(c.torque()),
                      figure(c.torque_over_limit_Nm), figure(c.joint_violation_rad), c.successes, c.tasks,
                      c.settings.value("plant", ""), c.settings.value("solver", ""),
                      parametersText(c.settings["parameters"]));
  }
  md += "\n## Sensitivity of the hit error\n\nSpearman's rank correlation of each swept parameter with |Δp| over the "
        "successful evaluations (positive: larger values, larger errors), and the median |Δp| per bin "
        "(sensitivity.png).\n\n| parameter | rank correlation | median \\|Δp\\| (mm) per bin: value → error |\n|---|---|---|\n";
  for (const Sensitivity& s : f.sensitivity) {
    std::string bins;
    for (const Sensitivity::Bin& b : s.bins) {
      bins += fmt::format("{}{} → {}", bins.empty() ? "" : "; ",
                          s.categories.empty() ? figure(b.value) : s.categories[static_cast<std::size_t>(b.value)],
                          mm(b.median_metric));
    }
    md += fmt::format("| {} | {} | {} |\n", s.name, figure(s.correlation), bins);
  }
  md += "\nPer evaluation: evaluations.csv. Plots: tradeoffs.png, sensitivity.png (each with its .dat and .gp).\n";
  return md;
}

/// Every file doggy sweep report can write: the output set.
std::vector<std::string> sweepReportOutputs() {
  std::vector<std::string> names = {"evaluations.csv", "summary.json", "report.md"};
  for (const char* plot : {"tradeoffs", "sensitivity"}) {
    for (std::string& name : plotFileNames(plot)) names.push_back(std::move(name));
  }
  return names;
}


// --- a game sweep (evaluation: game): every evaluation is a configuration ----------------------

bool isGameSweep(const ResolvedReport& run) { return run.sweep.value("evaluation", "bench") == "game"; }

std::string rate(double value) { return std::isfinite(value) ? fmt::format("{:.3f}", value) : "–"; }

/// One game: a design point with a plant and a solver, over the sweep's throws.
struct GameConfiguration {
  nlohmann::json settings;
  nlohmann::json figures;  // the game's (gameFigures)

  double hitRate() const { return metric(figures, "hit_rate"); }
  double landing() const { return metric(figures, "median_landing_error_m"); }
  /// No throw diverged: only such a game can be the best or on the front (a controller is
  /// safe before it hits well).
  bool safe() const { return figures.value("divergences", 0) == 0; }

  nlohmann::ordered_json json() const {
    nlohmann::ordered_json j = {{"parameters", settings.value("parameters", nlohmann::json::object())},
                                {"plant", settings.value("plant", "")},
                                {"solver", settings.value("solver", "")}};
    for (const char* key : {"throws", "reachable_throws", "hit_rate", "landing_within_0_5m_rate", "median_landing_error_m",
                            "divergences", "solve_time_p99_s", "camera_period_misses"}) {
      j[key] = figures.contains(key) ? figures[key] : nlohmann::json(nullptr);
    }
    return j;
  }
};

std::vector<GameConfiguration> gameConfigurations(const std::vector<Evaluation>& evaluations) {
  std::vector<GameConfiguration> list;
  for (const Evaluation& e : evaluations) list.push_back({e.settings, e.metrics});
  return list;
}

/// The games without a divergence that no other such game beats in both hit rate (higher) and
/// median landing error (lower), by increasing landing error; those without both figures are left
/// out.
std::vector<std::size_t> gameParetoFront(const std::vector<GameConfiguration>& list) {
  std::vector<std::size_t> candidates;
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (list[i].safe() && std::isfinite(list[i].hitRate()) && std::isfinite(list[i].landing())) candidates.push_back(i);
  }
  std::sort(candidates.begin(), candidates.end(), [&](std::size_t a, std::size_t b) {
    return list[a].landing() != list[b].landing() ? list[a].landing() < list[b].landing()
                                                  : list[a].hitRate() > list[b].hitRate();
  });
  std::vector<std::size_t> front;
  double best_hit_rate = -1.0;
  for (const std::size_t i : candidates) {
    if (list[i].hitRate() > best_hit_rate) {
      front.push_back(i);
      best_hit_rate = list[i].hitRate();
    }
  }
  return front;
}

/// Of the games without a divergence, the highest hit rate, ties broken by the lower landing
/// error; list.size() for none.
std::size_t bestGame(const std::vector<GameConfiguration>& list) {
  std::size_t best = list.size();
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (!list[i].safe() || !std::isfinite(list[i].hitRate())) continue;
    if (best == list.size() || list[i].hitRate() > list[best].hitRate() ||
        (list[i].hitRate() == list[best].hitRate() && list[i].landing() < list[best].landing())) {
      best = i;
    }
  }
  return best;
}

struct GameReportFigures {
  std::vector<GameConfiguration> list;
  std::vector<std::size_t> front;
  std::vector<Sensitivity> hit_rate, landing;
  std::map<std::string, int> statuses;
  std::size_t best = 0;
};

GameReportFigures gameReportFigures(const ResolvedReport& run) {
  GameReportFigures f;
  f.list = gameConfigurations(run.evaluations);
  f.front = gameParetoFront(f.list);
  f.hit_rate = sensitivities(run, kGameSensitivity);
  f.landing = sensitivities(run, kGameLandingSensitivity);
  for (const Evaluation& e : run.evaluations) ++f.statuses[e.row.status];
  f.best = bestGame(f.list);
  return f;
}

void writeGameTradeoffPlot(const OutputDirectory& out, const GameReportFigures& f, spdlog::logger& log) {
  PlotData data({"median_landing_error_m", "hit_rate", "on_front", "diverged"});
  double lowest_hit_rate = 1.0;
  for (std::size_t i = 0; i < f.list.size(); ++i) {
    if (std::isfinite(f.list[i].hitRate())) lowest_hit_rate = std::min(lowest_hit_rate, f.list[i].hitRate());
  }
  for (std::size_t i = 0; i < f.list.size(); ++i) {
    if (!std::isfinite(f.list[i].hitRate()) || !std::isfinite(f.list[i].landing())) continue;
    const bool on = std::find(f.front.begin(), f.front.end(), i) != f.front.end();
    data.addRow({f.list[i].landing(), f.list[i].hitRate(), on ? 1.0 : 0.0, f.list[i].safe() ? 0.0 : 1.0});
  }
  if (data.rows() == 0) {
    log.warn("sweep report: no game has both a hit rate and a landing, so tradeoffs.png is not drawn");
    return;
  }
  PngPlot plot;
  plot.name = "tradeoffs";
  plot.width_px = 900;
  plot.height_px = 650;
  // The hit rates often crowd below 1: the axis spans them with a margin (not gnuplot's
  // autoscale, which collapses when every game hits everything).
  const std::string y_range = fmt::format("set yrange [{:.3f}:1.01]\n", std::max(0.0, lowest_hit_rate - 0.05));
  plot.commands = R"gp(# Per game (design point x plant x solver, over the sweep's throws): columns of tradeoffs.dat:
# 1 median landing error of the rebounds (m), 2 hit rate of the reachable throws, 3 on the
# Pareto front (of the games without a divergence, no other has a higher hit rate and a lower
# landing error: 1/0), 4 a throw of the game diverged (1/0).
set title "doggy sweep report: hit rate against landing error, per game"
set grid
set xlabel "median landing error to the target (m)"
set ylabel "hit rate of the reachable throws"
set key bottom right
)gp" + y_range + R"gp(plot data_file using 1:($4 > 0 ? NaN : $2) with points pt 7 ps 0.8 lc rgb "gray40" title "games", \
     '' using 1:($4 > 0 ? $2 : NaN) with points pt 2 ps 1.5 lw 2 lc rgb "black" title "a throw diverged", \
     '' using 1:($3 > 0 ? $2 : NaN) with points pt 6 ps 2 lw 2 lc rgb "red" title "Pareto front"
)gp";
  renderLogged(out, plot, data, log);
}

Summary gameReportSummary(const ReportOptions& options, const ResolvedReport& run, const GameReportFigures& f) {
  Summary summary;
  summary["command"] = "sweep report";
  summary["doggy_version"] = std::string(doggyVersion());
  summary["status"] = "ok";
  summary["database"] = std::filesystem::absolute(options.db_file).string();
  summary["evaluation"] = "game";
  summary["game"] = run.sweep.value("game", nlohmann::json::object());
  summary["evaluations"] = run.evaluations.size();
  summary["statuses"] = f.statuses;
  summary["configurations"] = f.list.size();
  std::vector<std::string> names;
  for (const Sensitivity& s : f.hit_rate) names.push_back(s.name);
  summary["swept_parameters"] = names;
  summary["best"] = f.best < f.list.size() ? f.list[f.best].json() : nlohmann::ordered_json(nullptr);
  nlohmann::ordered_json front = nlohmann::ordered_json::array();
  for (const std::size_t i : f.front) front.push_back(f.list[i].json());
  summary["pareto"] = {{"hit_rate_landing_error", std::move(front)}};
  summary["sensitivity"] = sensitivityJson(f.hit_rate, kGameSensitivity);
  summary["landing_sensitivity"] = sensitivityJson(f.landing, kGameLandingSensitivity);
  return summary;
}

std::string gameRow(const GameConfiguration& c) {
  return fmt::format("| {} | {} | {} | {} | {} | {} | {} | {} |\n", rate(c.hitRate()),
                     rate(metric(c.figures, "landing_within_0_5m_rate")), rate(c.landing()),
                     c.figures.value("divergences", 0), figure(1e3 * metric(c.figures, "solve_time_p99_s")),
                     c.settings.value("plant", ""), c.settings.value("solver", ""), parametersText(c.settings["parameters"]));
}

std::string gameReportMarkdown(const ReportOptions& options, const ResolvedReport& run, const GameReportFigures& f) {
  const nlohmann::json game = run.sweep.value("game", nlohmann::json::object());
  std::string md = fmt::format(
      "# doggy sweep report: a game sweep\n\n"
      "Database {}: {} games (design point × plant × solver), each {} throws of seed {} in the {} scene, played as "
      "`doggy play --perception model` plays them. doggy {}.\n\nStatuses:",
      std::filesystem::absolute(options.db_file).string(), run.evaluations.size(), game.value("throws", 0),
      game.value("seed", 0), game.value("scene", "plain"), doggyVersion());
  for (const auto& [status, count] : f.statuses) md += fmt::format(" {} × {};", count, status);
  const std::string header =
      "| hit rate | within 0.5 m | median landing error (m) | divergences | solve p99 (ms) | plant | solver | "
      "parameters |\n|---|---|---|---|---|---|---|---|\n";
  md += "\n\n";
  if (f.best < f.list.size()) {
    md += "## The best game (no divergence, the highest hit rate, then the lowest landing error)\n\n" + header +
          gameRow(f.list[f.best]);
  }
  md += "\n## Pareto set: hit rate against landing error\n\nOf the games without a divergence, no other has both a "
        "higher hit rate and a lower median landing error (tradeoffs.png; a game with a diverged throw is never on "
        "it).\n\n" + header;
  for (const std::size_t i : f.front) md += gameRow(f.list[i]);
  md += "\n## Sensitivities\n\nSpearman's rank correlation of each swept parameter with the hit rate and with the "
        "median landing error over the games (positive: larger values, larger figures; – where a figure does not "
        "vary), and the median hit rate per bin (sensitivity.png: the landing error per game and bin).\n\n"
        "| parameter | with hit rate | with landing error | median hit rate per bin: value → rate |\n|---|---|---|---|\n";
  for (std::size_t j = 0; j < f.hit_rate.size(); ++j) {
    const Sensitivity& s = f.hit_rate[j];
    std::string bins;
    for (const Sensitivity::Bin& b : s.bins) {
      bins += fmt::format("{}{} → {}", bins.empty() ? "" : "; ",
                          s.categories.empty() ? figure(b.value) : s.categories[static_cast<std::size_t>(b.value)],
                          rate(b.median_metric));
    }
    md += fmt::format("| {} | {} | {} | {} |\n", s.name, figure(s.correlation), figure(f.landing[j].correlation), bins);
  }
  md += "\nPer game: evaluations.csv (every figure of docs/game.md as metrics.*). Plots: tradeoffs.png, "
        "sensitivity.png (each with its .dat and .gp).\n";
  return md;
}

int gameReport(const ReportOptions& options, const ResolvedReport& run, spdlog::logger& log) {
  const GameReportFigures figures = gameReportFigures(run);
  OutputDirectory out = OutputDirectory::create(options.out_dir, sweepReportOutputs());
  writeEvaluationsCsv(out, run.evaluations);
  writeGameTradeoffPlot(out, figures, log);
  // The hit rate saturates near 1 over most weights; the landing error is what tells them apart.
  writeSensitivityPlot(out, figures.landing, kGameLandingSensitivity, log);
  writeSummary(out, gameReportSummary(options, run, figures));
  out.writeFile("report.md", gameReportMarkdown(options, run, figures));
  out.commit();
  log.info("sweep report: {} games, {} on the hit-rate/landing Pareto front; wrote {}", run.evaluations.size(),
           figures.front.size(), out.path().string());
  return kExitOk;
}

int report(const ReportOptions& options, const ResolvedReport& run, spdlog::logger& log) {
  if (isGameSweep(run)) return gameReport(options, run, log);
  const ReportFigures figures = reportFigures(run);
  OutputDirectory out = OutputDirectory::create(options.out_dir, sweepReportOutputs());
  writeEvaluationsCsv(out, run.evaluations);
  writeTradeoffPlot(out, figures.list, figures.fronts, log);
  writeSensitivityPlot(out, figures.sensitivity, kBenchSensitivity, log);
  writeSummary(out, reportSummary(options, run, figures));
  out.writeFile("report.md", reportMarkdown(options, run, figures));
  out.commit();
  log.info("sweep report: {} evaluations, {} configurations, {} on the torque-use Pareto front; wrote {}",
           run.evaluations.size(), figures.list.size(), figures.fronts[0].size(), out.path().string());
  return kExitOk;
}

ResolvedReport resolveReport(const ReportOptions& options) {
  std::error_code ignored;
  if (!std::filesystem::is_regular_file(options.db_file, ignored)) {
    throw UsageError(fmt::format("--db: no database {}", options.db_file.string()));
  }
  if (std::string problem = OutputDirectory::problemWith(options.out_dir); !problem.empty()) throw UsageError(problem);
  ResolvedReport run;
  try {
    const SweepStore store(options.db_file, SweepStoreAccess::kReadOnly);
    const std::optional<std::string> sweep = store.meta("sweep");
    if (!sweep) throw UsageError(fmt::format("--db: {} was not written by doggy sweep (no meta 'sweep')", options.db_file.string()));
    run.sweep = nlohmann::json::parse(*sweep);
    for (SweepRow& row : store.rows()) {
      Evaluation e;
      e.settings = nlohmann::json::parse(row.settings_json);
      e.metrics = nlohmann::json::parse(row.metrics_json);
      e.row = std::move(row);
      run.evaluations.push_back(std::move(e));
    }
  } catch (const SweepStoreError& error) {
    throw UsageError(fmt::format("--db: not a sweep database: {}", error.what()));
  } catch (const nlohmann::json::exception& error) {
    throw UsageError(fmt::format("--db: {}: a row is not valid JSON: {}", options.db_file.string(), error.what()));
  }
  if (run.evaluations.empty()) throw UsageError(fmt::format("--db: {} holds no evaluations", options.db_file.string()));
  requireGnuplot();
  return run;
}

}  // namespace

Subcommand addSweepReportCommand(CLI::App& sweep) {
  CLI::App* command = sweep.add_subcommand(
      "report",
      "Report a sweep database: evaluations.csv (every setting and metric), tradeoffs.png (hit error against torque "
      "use and constraint violations, Pareto fronts circled), sensitivity.png (hit error against each swept "
      "parameter), summary.json and report.md (the Pareto set, sensitivities).");
  auto options = std::make_shared<ReportOptions>();
  command->add_option("--db", options->db_file, "the sweep database")->required()->type_name("FILE");
  options->out_dir = "doggy-out/sweep-report";
  command->add_option("--out", options->out_dir, "output folder, created if missing; default: doggy-out/sweep-report")
      ->type_name("DIR");
  command->footer(
      "Exit status: 0 written; 1 an output could not be written; 2 missing or invalid database, an empty one, a bad "
      "--out, or no gnuplot (nothing written). Every file and key: experiments/command_line/sweep_report_command.hpp.");
  return Subcommand{command, [options](const CommandStreams& streams) {
                      return runCommand<UsageError, PlotError>(
                          "sweep report", streams, [&] { return resolveReport(*options); },
                          [&](const ResolvedReport& run) {
                            const std::shared_ptr<spdlog::logger> log = makeCommandLogger("sweep", streams.err);
                            return report(*options, run, *log);
                          });
                    }};
}

}  // namespace doggy::experiments
