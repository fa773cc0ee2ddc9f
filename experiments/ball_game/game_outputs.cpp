#include "game_outputs.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>

#include <fmt/format.h>

#include "doggy/ball_task/ball_task.hpp"
#include "json_summary.hpp"
#include "doggy/ball_task/tracked_task.hpp"

namespace doggy::experiments {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The prediction-error plot's bins of time before impact.
constexpr double kPlotBin_s = 0.02, kPlotSpan_s = 0.8;


double share(int part, int whole) { return whole > 0 ? static_cast<double>(part) / whole : kNaN; }

std::int64_t flag(bool value) { return value ? 1 : 0; }

}  // namespace

nlohmann::ordered_json perceptionMeasured(const std::vector<ThrowOutcome>& outcomes, bool images) {
  PerceptionTally all;
  for (const ThrowOutcome& o : outcomes) all.add(o.perception);
  const auto figure = [images](double value) { return images ? nlohmann::ordered_json(value) : nlohmann::ordered_json(nullptr); };
  const auto rms = [&all](int axis) {
    return all.centroid_errors > 0 ? std::sqrt(all.centroid_error_squares_px2[axis] / all.centroid_errors) : kNaN;
  };
  nlohmann::ordered_json measured;
  measured["frames"] = all.frames;
  measured["false_candidates_per_frame"] = share(all.false_candidates, all.frames);
  measured["whole_ball_images"] = images ? nlohmann::ordered_json(all.whole_ball_images) : nlohmann::ordered_json(nullptr);
  measured["ball_miss_rate"] = figure(share(all.missed_ball_images, all.whole_ball_images));
  measured["centroid_rms_x_px"] = figure(rms(0));
  measured["centroid_rms_y_px"] = figure(rms(1));
  return measured;
}

std::vector<std::string> gameThrowColumns() {
  return {"solver", "throw", "thrower_x_m", "thrower_y_m", "thrower_z_m", "aimed", "reachable", "true_status", "tracked",
          "tasks_issued", "false_tracks", "tasks_from_clutter", "touched", "hit", "rest_yaw_rad", "contact_time_s", "contact_offset_m", "head_speed_at_contact_mps", "landed",
          "landing_x_m", "landing_y_m", "landing_z_m", "landing_error_m", "solves", "failed_solves",
          "refused_policies", "camera_period_misses", "worst_solve_time_s", "divergence", "joint_limit_excess_rad",
          "returned_to_rest", "run_status", "wall_time_s"};
}

void writeGameThrowRow(CsvWriter& csv, const ThrowOutcome& o) {
  const Eigen::Vector3d nan3 = Eigen::Vector3d::Constant(kNaN);
  csv.addText(o.solver).add(static_cast<std::int64_t>(o.index)).add(o.thrower_m).add(flag(o.aimed)).add(flag(o.reachable));
  csv.addText(o.true_status).add(flag(o.tracked)).add(static_cast<std::int64_t>(o.tasks_issued));
  csv.add(static_cast<std::int64_t>(o.false_tracks)).add(static_cast<std::int64_t>(o.tasks_from_clutter)).add(flag(o.touched));
  csv.add(flag(o.hit)).add(o.rest_yaw_rad);
  csv.add(o.touched ? o.contact_time_s : kNaN).add(o.hit ? o.contact_offset_m : kNaN);
  csv.add(o.touched ? o.head_speed_at_contact_mps : kNaN).add(flag(o.landed));
  csv.add(o.landed ? o.landing_m : nan3).add(o.landed ? o.landing_error_m : kNaN);
  csv.add(static_cast<std::int64_t>(o.solves)).add(static_cast<std::int64_t>(o.failed_solves));
  csv.add(static_cast<std::int64_t>(o.refused_policies)).add(static_cast<std::int64_t>(o.camera_period_misses));
  csv.add(o.worst_solve_time_s).add(flag(o.divergence)).add(o.joint_limit_excess_rad).add(flag(o.returned_to_rest));
  std::string status = o.run_status;
  std::replace(status.begin(), status.end(), ' ', '_');
  csv.addText(status).add(o.wall_time_s);
  csv.endRow();
}

nlohmann::ordered_json gameFigures(const std::vector<ThrowOutcome>& outcomes, double camera_period_s) {
  int false_tracks = 0, clutter_tasks = 0, clutter_throws = 0;
  int touches = 0, reachable = 0, hits = 0, reachable_hits = 0, unreachable_hits = 0, within = 0, divergences = 0, misses = 0,
      solves = 0, refused = 0, failed = 0, tracked = 0, returned = 0, landed = 0;
  std::vector<double> landing_errors, solve_times, offsets;
  std::map<std::string, int> decisions;  // frames of reachable throws per task decision
  for (const ThrowOutcome& o : outcomes) {
    if (o.reachable) {
      for (const GameFrame& f : o.frames) ++decisions[std::string(ball_task::decisionName(f.decision))];
    }
    reachable += o.reachable ? 1 : 0;
    hits += o.hit ? 1 : 0;
    touches += o.touched ? 1 : 0;
    false_tracks += o.false_tracks;
    clutter_tasks += o.tasks_from_clutter;
    clutter_throws += o.tasks_from_clutter > 0 ? 1 : 0;
    reachable_hits += o.hit && o.reachable ? 1 : 0;
    unreachable_hits += o.hit && !o.reachable ? 1 : 0;
    tracked += o.reachable && o.tracked ? 1 : 0;
    divergences += o.divergence ? 1 : 0;
    misses += o.camera_period_misses;
    solves += o.solves;
    refused += o.refused_policies;
    failed += o.failed_solves;
    returned += o.returned_to_rest ? 1 : 0;
    solve_times.insert(solve_times.end(), o.solve_times_s.begin(), o.solve_times_s.end());
    if (o.hit && std::isfinite(o.contact_offset_m)) offsets.push_back(o.contact_offset_m);
    if (!o.hit) continue;
    landed += o.landed ? 1 : 0;
    if (!o.landed) continue;
    landing_errors.push_back(o.landing_error_m);
    within += o.landing_error_m <= kLandingWithin_m ? 1 : 0;
  }
  nlohmann::ordered_json json;
  json["throws"] = outcomes.size();
  json["reachable_throws"] = reachable;
  json["touches"] = touches;
  json["hits"] = hits;
  json["hits_of_reachable"] = reachable_hits;
  json["hits_of_unreachable"] = unreachable_hits;
  json["hit_rate"] = share(reachable_hits, reachable);
  json["tracked_rate"] = share(tracked, reachable);
  json["false_tracks_per_100_throws"] = outcomes.empty() ? kNaN : 100.0 * false_tracks / static_cast<double>(outcomes.size());
  json["tasks_from_clutter"] = clutter_tasks;
  json["throws_moved_by_clutter"] = clutter_throws;
  json["landed_hits"] = landed;
  json["landing_within_0_5m_rate"] = share(within, hits);
  json["median_landing_error_m"] = lowerQuantile(landing_errors, 0.5);
  json["p90_landing_error_m"] = lowerQuantile(landing_errors, 0.9);
  json["median_contact_offset_m"] = lowerQuantile(offsets, 0.5);
  json["divergences"] = divergences;
  json["solves"] = solves;
  json["failed_solves"] = failed;
  json["refused_policies"] = refused;
  json["solve_time_median_s"] = lowerQuantile(solve_times, 0.5);
  json["solve_time_p99_s"] = lowerQuantile(solve_times, 0.99);
  json["solve_time_max_s"] = solve_times.empty() ? kNaN : *std::max_element(solve_times.begin(), solve_times.end());
  json["camera_period_s"] = camera_period_s;
  json["camera_period_misses"] = misses;
  json["returned_to_rest_rate"] = share(returned, static_cast<int>(outcomes.size()));
  json["decisions_of_reachable_throws"] = decisions;
  return json;
}

std::vector<std::string> solverTableColumns() {
  return {"solver", "deadline_s", "throws", "reachable_throws", "hit_rate", "landing_within_0_5m_rate",
          "median_landing_error_m", "solve_time_median_s", "solve_time_p90_s", "solve_time_p99_s", "solve_time_max_s",
          "camera_period_misses", "failed_solves", "refused_policies", "divergences", "wall_time_s"};
}

void writeSolverRow(CsvWriter& csv, const std::string& solver, std::optional<double> deadline_s,
                    const std::vector<ThrowOutcome>& outcomes, const nlohmann::ordered_json& figures,
                    double wall_time_s) {
  std::vector<double> solve_times;
  for (const ThrowOutcome& o : outcomes) solve_times.insert(solve_times.end(), o.solve_times_s.begin(), o.solve_times_s.end());
  const auto number = [&figures](const char* key) {
    return figures.at(key).is_number() ? figures.at(key).get<double>() : kNaN;
  };
  csv.addText(solver).add(deadline_s.value_or(kNaN)).add(static_cast<std::int64_t>(outcomes.size()));
  csv.add(static_cast<std::int64_t>(figures.at("reachable_throws").get<int>())).add(number("hit_rate"));
  csv.add(number("landing_within_0_5m_rate")).add(number("median_landing_error_m"));
  csv.add(lowerQuantile(solve_times, 0.5)).add(lowerQuantile(solve_times, 0.9)).add(lowerQuantile(solve_times, 0.99));
  csv.add(number("solve_time_max_s"));
  for (const char* key : {"camera_period_misses", "failed_solves", "refused_policies", "divergences"}) {
    csv.add(static_cast<std::int64_t>(figures.at(key).get<int>()));
  }
  csv.add(wall_time_s);
  csv.endRow();
}

PlotData hitMapData(const std::vector<ThrowOutcome>& outcomes) {
  PlotData data({"left", "up", "reachable"});
  for (const ThrowOutcome& o : outcomes) {
    if (!o.hit) continue;
    // The head seen from the pivot: "up" is +z's part orthogonal to the radial, "left" completes
    // the frame (radial × up points to the head's left as the robot faces the ball).
    const Eigen::Vector3d& radial = o.contact_radial;
    const Eigen::Vector3d up = (Eigen::Vector3d::UnitZ() - radial.z() * radial).normalized();
    const Eigen::Vector3d left = up.cross(radial);
    data.addRow({o.contact_normal.dot(left), o.contact_normal.dot(up), o.reachable ? 1.0 : 0.0});
  }
  return data;
}

PngPlot hitMapPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "hit_map";
  plot.width_px = 900;
  plot.height_px = 900;
  plot.commands = fmt::format(
      "# Where the ball touched the head, seen from the pivot: the contact normal's components along\n"
      "# the head's left and up directions, orthogonal to the radial from the pivot (0, 0: the head's\n"
      "# outermost point; the unit circle: its rim).\n"
      "set title {} noenhanced\nset size square\nset xrange [-1:1]\nset yrange [-1:1]\nset grid\n"
      "set xlabel 'contact normal, left component'\nset ylabel 'contact normal, up component'\nset parametric\nset trange [0:2*pi]\n"
      "plot cos(t), sin(t) with lines lc 'grey' title 'rim', \\\n"
      "     data_file using 1:($3 > 0.5 ? $2 : 1/0) with points pt 7 ps 0.6 title 'reachable throws', \\\n"
      "     data_file using 1:($3 < 0.5 ? $2 : 1/0) with points pt 6 ps 0.8 title 'other throws'\n",
      gnuplotString(title));
  return plot;
}

PlotData landingData(const std::vector<ThrowOutcome>& outcomes) {
  PlotData data({"towards_robot_m", "sideways_m"});
  for (const ThrowOutcome& o : outcomes) {
    if (!o.hit || !o.landed) continue;
    // The target's frame: x from the target towards the robot (the yaw axis), y to its left.
    const Eigen::Vector2d towards = -o.target_m.head<2>().normalized();
    const Eigen::Vector2d side(-towards.y(), towards.x());
    const Eigen::Vector2d d = (o.landing_m - o.target_m).head<2>();
    data.addRow({d.dot(towards), d.dot(side)});
  }
  return data;
}

PngPlot landingPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "landing";
  plot.width_px = 900;
  plot.height_px = 900;
  plot.commands = fmt::format(
      "# Where the rebounds came down through the target's height, relative to the target (the thrower's\n"
      "# hand): along the line towards the robot and sideways; the circle is 0.5 m.\n"
      "set title {} noenhanced\nset size square\nset grid\nset xlabel 'towards the robot (m)'\n"
      "set ylabel 'sideways (m)'\nset xrange [-3:3]\nset yrange [-3:3]\nset parametric\nset trange [0:2*pi]\n"
      "plot {}*cos(t), {}*sin(t) with lines lc 'grey' title '0.5 m', \\\n"
      "     data_file using 1:2 with points pt 7 ps 0.6 title 'landings'\n",
      gnuplotString(title), kLandingWithin_m, kLandingWithin_m);
  return plot;
}

PlotData gamePredictionErrorData(const std::vector<ThrowOutcome>& outcomes) {
  std::map<int, std::vector<double>> binned;
  for (const ThrowOutcome& o : outcomes) {
    for (const GameFrame& f : o.frames) {
      if (!std::isfinite(f.hit_point_error_m) || !(f.time_to_true_impact_s >= 0.0) || f.time_to_true_impact_s > kPlotSpan_s) {
        continue;
      }
      binned[static_cast<int>(f.time_to_true_impact_s / kPlotBin_s)].push_back(f.hit_point_error_m);
    }
  }
  PlotData data({"time_before_impact_s", "median_m", "p95_m", "frames"});
  for (const auto& [bin, errors] : binned) {
    data.addRow({(bin + 0.5) * kPlotBin_s, lowerQuantile(errors, 0.5), lowerQuantile(errors, 0.95),
                 static_cast<double>(errors.size())});
  }
  return data;
}

PngPlot gamePredictionErrorPlot(const std::string& title) {
  PngPlot plot;
  plot.name = "prediction_error";
  plot.width_px = 1100;
  plot.height_px = 650;
  plot.commands = fmt::format(
      "# The predicted first touch of the hitting region against the true flight's, over every camera\n"
      "# frame of every throw, binned by the time to the true impact (20 ms): median and p95.\n"
      "set title {} noenhanced\nset xlabel 'time before impact (s)'\nset ylabel 'hit point error (m)'\n"
      "set logscale y\nset grid\nset xrange [*:*] reverse\nset key top right\n"
      "plot data_file using 1:2 with linespoints lw 2 title 'median', \\\n"
      "     data_file using 1:3 with lines lw 1 dt 2 title 'p95'\n",
      gnuplotString(title));
  return plot;
}

}  // namespace doggy::experiments
