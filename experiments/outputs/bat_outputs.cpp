#include "bat_outputs.hpp"

#include <algorithm>
#include <cstdint>
#include <utility>

#include <fmt/format.h>

#include "csv_writer.hpp"
#include "plant_state_columns.hpp"

namespace doggy::experiments {
namespace {

// --- trajectory.csv and solves.csv ------------------------------------------------------------

std::vector<std::string> trajectoryColumns() {
  std::vector<std::string> columns = timeAndPlantStateColumns();
  for (const char* name : {"torque_command_{}_Nm", "pwm_command_{}", "pwm_applied_{}", "current_{}_A",
                           "motor_torque_{}_Nm"}) {
    for (int motor = 1; motor <= 3; ++motor) columns.push_back(fmt::format(fmt::runtime(name), motor));
  }
  for (const char* name : {"head_x_m", "head_y_m", "head_z_m", "head_vx_mps", "head_vy_mps", "head_vz_mps",
                           "policy_solve", "policy_index", "policy_source"}) {
    columns.emplace_back(name);
  }
  // The controller's view of the rigid state: the firmware's Kalman filter estimate with
  // --firmware sil/pil, the true state otherwise; then the firmware's mode (0 idle, 1 schedule,
  // 2 fallback).
  for (const char* name : {"ctrl_q{}_rad", "ctrl_dq{}_rad_per_s", "ctrl_theta{}_rad", "ctrl_dtheta{}_rad_per_s"}) {
    for (int joint = 1; joint <= 3; ++joint) columns.push_back(fmt::format(fmt::runtime(name), joint));
  }
  columns.emplace_back("firmware_mode");
  return columns;
}

}  // namespace

void writeTrajectory(const OutputDirectory& out, const ClosedLoopResult& result, std::string_view name) {
  AtomicFile file = out.open(std::string(name));
  CsvWriter csv(file, trajectoryColumns());
  for (const ClosedLoopSample& s : result.samples) {
    csv.add(s.time_s);
    for (Eigen::Index i = 0; i < s.state.size(); ++i) csv.add(s.state[i]);
    csv.add(s.torque_command_Nm);
    csv.add(s.pwm_command);
    csv.add(s.pwm_applied);
    csv.add(s.current_A);
    csv.add(s.motor_torque_Nm);
    csv.add(s.head_position_m);
    csv.add(s.head_velocity_mps);
    csv.add(static_cast<std::int64_t>(s.policy_solve));
    csv.add(static_cast<std::int64_t>(s.policy_index));
    csv.add(static_cast<std::int64_t>(s.policy_source));  // 0 zero, 1 solver, 2 hold pose
    for (Eigen::Index i = 0; i < s.controller_state.size(); ++i) csv.add(s.controller_state[i]);
    csv.add(static_cast<std::int64_t>(s.firmware_mode));
    csv.endRow();
  }
  file.commit();
}

void writeSolves(const OutputDirectory& out, const ClosedLoopResult& result, std::string_view name) {
  // The status is text, so this table is written directly (same number format as CsvWriter).
  std::string text =
      "solve,sample,time_s,task,hit_time_s,status,applied,iterations,solve_time_s,cost,"
      "predicted_max_torque_violation_Nm,predicted_max_joint_limit_violation_rad,guard,fallback,"
      "played_joint_excess_rad,played_feed_forward_Nm,horizon_joint_excess_rad,horizon_feed_forward_Nm\n";
  for (std::size_t i = 0; i < result.solves.size(); ++i) {
    const ClosedLoopSolve& s = result.solves[i];
    text += fmt::format("{},{},{:.9g},{},{:.9g},{},{},{},{:.9g},{:.9g},{:.9g},{:.9g},{},{},{:.9g},{:.9g},{:.9g},{:.9g}\n",
                        i, s.sample, s.time_s, s.hit_task ? "hit" : "wait", s.hit_time_s, s.status, s.applied ? 1 : 0,
                        s.iterations, s.solve_time_s, s.cost, s.predicted_max_torque_violation_Nm,
                        s.predicted_max_joint_limit_violation_rad, solvers::toString(s.guard.refusal),
                        s.fallback.empty() ? "-" : s.fallback, s.guard.played_joint_excess_rad,
                        s.guard.played_feed_forward_Nm, s.guard.horizon_joint_excess_rad,
                        s.guard.horizon_feed_forward_Nm);
  }
  out.writeFile(std::string(name), text);
}

PlotData batPlotData(const ClosedLoopResult& result) {
  PlotData data({"time_s", "q1_deg", "q2_deg", "q3_deg", "theta1_deg", "theta2_deg", "theta3_deg",
                 "dq1_deg_per_s", "dq2_deg_per_s", "dq3_deg_per_s", "dtheta1_deg_per_s", "dtheta2_deg_per_s",
                 "dtheta3_deg_per_s", "u1_Nm", "u2_Nm", "u3_Nm", "tau_m1_Nm", "tau_m2_Nm", "tau_m3_Nm",
                 "policy_refused", "holding_pose"});
  // Samples at which the guard refused a policy: 1 there, else 0.
  std::vector<char> refused(result.samples.size(), 0);
  for (const ClosedLoopSolve& solve : result.solves) {
    if (solve.refused && solve.sample >= 0 && static_cast<std::size_t>(solve.sample) < refused.size()) {
      refused[static_cast<std::size_t>(solve.sample)] = 1;
    }
  }
  const double k = kDegreesPerRadian;
  for (std::size_t n = 0; n < result.samples.size(); ++n) {
    const ClosedLoopSample& s = result.samples[n];
    const auto& x = s.state;
    const auto& u = s.torque_command_Nm;
    const auto& tau = s.motor_torque_Nm;
    data.addRow({s.time_s, k * x[kLinkQ], k * x[kLinkQ + 1], k * x[kLinkQ + 2], k * x[kTheta], k * x[kTheta + 1],
                 k * x[kTheta + 2], k * x[kLinkQd], k * x[kLinkQd + 1], k * x[kLinkQd + 2], k * x[kThetad],
                 k * x[kThetad + 1], k * x[kThetad + 2], u[0], u[1], u[2], tau[0], tau[1], tau[2],
                 static_cast<double>(refused[n]), s.policy_source == PolicySource::kHoldPose ? 1.0 : 0.0});
  }
  return data;
}

std::string formatTriple(const Eigen::Vector3d& v, double scale, const char* format) {
  return fmt::format("({}, {}, {})", fmt::format(fmt::runtime(format), scale * v.x()),
                     fmt::format(fmt::runtime(format), scale * v.y()), fmt::format(fmt::runtime(format), scale * v.z()));
}

// --- bat.png ----------------------------------------------------------------------------------

PngPlot batPlot(std::string name, const std::string& line1, const std::vector<double>& hit_times_s,
                const ClosedLoopResult& result) {
  std::string line2;
  if (result.position_error_m && result.velocity_error_mps) {
    line2 = fmt::format("at t_d: position error {} mm, velocity error {} m/s; status {}",
                        formatTriple(*result.position_error_m, 1e3, "{:.2f}"),
                        formatTriple(*result.velocity_error_mps, 1.0, "{:.3f}"), result.status());
  } else {
    line2 = fmt::format("status {}", result.status());
  }
  if (result.refused_policies > 0) {
    line2 += fmt::format("; policy guard: {} refused, pose held {} times", result.refused_policies,
                         result.hold_pose_entries);
  }
  const double end_s = result.samples.empty() ? 1.0 : std::max(result.samples.back().time_s, 1e-3);
  std::string hit_marker;
  for (std::size_t i = 0; i < hit_times_s.size(); ++i) {
    hit_marker += fmt::format("set arrow {0} from {1}, graph 0 to {1}, graph 1 nohead dt 4 lw 1 lc rgb \"black\"\n"
                              "set label {0} \"t_d\" at {1}, graph 0.05 offset 0.5, 0\n",
                              i + 1, hit_times_s[i]);
  }
  PngPlot plot;
  plot.name = std::move(name);
  plot.width_px = 1600;
  plot.height_px = 1100;
  plot.commands = fmt::format(
      R"gp(# Joint positions, velocities and torques as in thesis Fig. 5.4-5.6.
# Columns of bat.dat: 1 time_s, 2-4 q1..q3 (deg), 5-7 theta1..theta3 (deg), 8-10 dq1..dq3
# (deg/s), 11-13 dtheta1..dtheta3 (deg/s), 14-16 commanded u1..u3 (N m), 17-19 produced
# tau_m1..tau_m3 (N m), 20 policy_refused (1 at a sample whose solve the policy guard refused),
# 21 holding_pose (1 while the guard's hold-pose controller commands); joints 1, 2, 3 = yaw,
# pitch, roll.
array joint_name[3] = ["yaw", "pitch", "roll"]
array joint_color[3] = ["#d62728", "#2ca02c", "#1f77b4"]  # red, green, blue as in the thesis
tau_lim = {}
set multiplot layout 3,3 rowsfirst title {} . "\n" . {} noenhanced font ",11"
set grid
set offsets 0, 0, graph 0.3, graph 0.05
set key top center horizontal samplen 3
set xrange [0:{}]
{}set xlabel "time (s)"
{}set ylabel "torque (N m)"
do for [j = 1:3] {{
  set title sprintf("%s torque", joint_name[j])
  plot data_file using 1:(column(13 + j)) with lines lw 1.5 lc rgb joint_color[j] title "commanded u", \
       data_file using 1:(column(16 + j)) with lines lw 1.5 dt 2 lc rgb "black" title "produced τ_m", \
       tau_lim with lines dt 3 lc rgb "gray40" title "±τ_{{lim}}", \
       -tau_lim with lines dt 3 lc rgb "gray40" notitle, \
       data_file using 1:(column(20) > 0 ? 0 : NaN) with points pt 6 ps 1.5 lc rgb "#ff7f0e" title "policy refused", \
       data_file using 1:(column(21) > 0 ? 0 : NaN) with lines lw 6 lc rgb "#9467bd" title "holding pose"
}}
unset multiplot
)gp",
      result.torque_limit_Nm, gnuplotString(line1), gnuplotString(line2), end_s, hit_marker,
      jointStatePanelsGnuplot());
  return plot;
}


std::string formatErrors(const ClosedLoopResult& result) {
  if (!result.position_error_m || !result.velocity_error_mps) return "no hit sample";
  return fmt::format("position error {} mm (|e| = {:.2f} mm), velocity error {} m/s (|e| = {:.3f} m/s)",
                     formatTriple(*result.position_error_m, 1e3, "{:.2f}"), 1e3 * result.position_error_m->norm(),
                     formatTriple(*result.velocity_error_mps, 1.0, "{:.3f}"), result.velocity_error_mps->norm());
}

nlohmann::ordered_json toJson(const Eigen::Vector3d& values) {
  return nlohmann::ordered_json::array({values[0], values[1], values[2]});
}

nlohmann::ordered_json toJson(const std::optional<Eigen::Vector3d>& values) {
  return values ? toJson(*values) : nlohmann::ordered_json(nullptr);
}

nlohmann::ordered_json normJson(const std::optional<Eigen::Vector3d>& values) {
  return values ? nlohmann::ordered_json(values->norm()) : nlohmann::ordered_json(nullptr);
}

}  // namespace doggy::experiments

namespace doggy::experiments {

nlohmann::ordered_json policyGuardJson(const ClosedLoopResult& result) {
  return {{"refused_policies", result.refused_policies},
          {"kept_policies", result.kept_policies},
          {"hold_pose_entries", result.hold_pose_entries},
          {"samples_holding_pose", result.samples_holding_pose},
          {"first_policy_resolves", result.first_policy_resolves},
          {"first_refusal", result.first_refusal.empty() ? nlohmann::ordered_json(nullptr)
                                                         : nlohmann::ordered_json(result.first_refusal)}};
}

nlohmann::ordered_json firmwareReportJson(const FirmwareRunReport& report) {
  const auto errors = [](const Eigen::Vector4d& e) {
    return nlohmann::ordered_json{{"q_rad", e(0)}, {"dq_rad_per_s", e(1)}, {"theta_rad", e(2)}, {"dtheta_rad_per_s", e(3)}};
  };
  const fw::FirmwareCounters& c = report.counters;
  nlohmann::ordered_json rejected;
  const char* reasons[] = {"none", "cobs", "too_short", "too_long", "crc", "version", "type"};
  for (std::size_t i = 1; i < 7; ++i) rejected[reasons[i]] = c.frames_rejected[i];
  nlohmann::ordered_json counters{{"frames_accepted", c.frames_accepted},
                                  {"frames_rejected", rejected},
                                  {"messages_rejected", c.messages_rejected},
                                  {"gain_steps_accepted", c.gain_steps_accepted},
                                  {"gain_steps_stale", c.gain_steps_stale},
                                  {"fallbacks", c.fallbacks},
                                  {"current_limit_activations", c.current_limit_activations},
                                  {"clamp_activations", c.clamp_activations},
                                  {"measurements_gated", c.measurements_gated},
                                  {"estimator_resets", c.estimator_resets},
                                  {"joint_range_activations", c.joint_range_activations}};
  return nlohmann::ordered_json{{"samples_in_fallback", report.samples_in_fallback},
                                {"samples_idle", report.samples_idle},
                                {"fallbacks", c.fallbacks},
                                {"estimation_rms_error", errors(report.rms_error)},
                                {"estimation_max_error", errors(report.max_error)},
                                {"bytes_to_firmware", report.bytes_to_firmware},
                                {"bytes_from_firmware", report.bytes_from_firmware},
                                {"counters", counters},
                                {"max_instructions_per_step", report.max_instructions_per_step},
                                {"median_instructions_per_step", report.median_instructions_per_step},
                                {"max_policy_mismatch_Nm", report.max_policy_mismatch_Nm}};
}

}  // namespace doggy::experiments
