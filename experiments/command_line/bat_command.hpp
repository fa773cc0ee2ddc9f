#pragma once
// `doggy bat`: one batting task in closed loop (thesis §5.5, Pseudo Code 1 or 2; closed_loop.hpp)
// against the continuous-time plant, with the results written into --out:
//
// - config.yaml     every option value as resolved (defaults included), the derived run facts
//                   (sample time, samples, hit sample, horizon steps, plant effects), the full
//                   robot parameters (formatParameters) and the batting config
//                   (problems::formatBattingConfig).
// - trajectory.csv  a header line, then one row per 4 ms sample k = 0..K from t = 0: time_s; the
//                   true plant state in the bearing layout of eq. (3.19) (q_b1_rad, q_b2_rad,
//                   q1_rad…q3_rad, dq_b1_rad_per_s…dq3_rad_per_s, theta1_rad…theta3_rad,
//                   dtheta1_rad_per_s…dtheta3_rad_per_s; the bearing columns stay 0 without the
//                   bearing); the command issued at time_s and held to the next sample:
//                   torque_command_1..3_Nm (u_k of the policy), pwm_command_1..3; at time_s
//                   after the current limitation: pwm_applied_1..3, current_1..3_A,
//                   motor_torque_1..3_Nm (τ_m produced); the true head centre head_x/y/z_m and
//                   velocity head_vx/vy/vz_mps (bearing chain when the plant has the bearing);
//                   policy_solve (row of solves.csv whose policy produced u_k, −1 = the initial
//                   zero policy or the guard's hold), policy_index (its step j) and
//                   policy_source (0 zero policy, 1 a solver's, 2 the policy guard's hold pose);
//                   the controller's view of the
//                   rigid state ctrl_q1_rad…ctrl_dtheta3_rad_per_s (the firmware's Kalman
//                   estimate with --firmware sil, else the true state) and firmware_mode (0 idle,
//                   1 schedule, 2 fallback; 1 without firmware). The last row's command is issued
//                   but not simulated (the run ends). Index 1, 2, 3 = yaw, pitch, roll.
// - solves.csv      one row per solve: solve, sample, time_s, task (hit|wait), hit_time_s
//                   (remaining t_d, 0 when waiting; with delay compensation counted from the
//                   predicted sample k + d), status (solvers::toString), applied (1 if
//                   its policy was handed on), iterations, solve_time_s, cost,
//                   predicted_max_torque_violation_Nm, predicted_max_joint_limit_violation_rad,
//                   guard (the policy guard's verdict: accepted or the refusal,
//                   solvers::toString(PolicyRefusal); "accepted" also without a policy), fallback
//                   (after a failed or refused solve: kept or hold, else -), and the guard's
//                   figures played_joint_excess_rad, played_feed_forward_Nm,
//                   horizon_joint_excess_rad, horizon_feed_forward_Nm (0 without a policy).
// - summary.json    keys, in this order: command ("bat"), doggy_version, status ("ok", "solver
//                   failure" or "plant failure"), message ("" when ok), task {kind ("hit" or
//                   "wait"), hit_time_s, position_m [3], velocity_mps [3]} (null entries when
//                   waiting), solver, mode ("mpc"|"open-loop"), plant
//                   ("nominal"|"bearing"|"coriolis"|"bearing+coriolis"), model {belt_damping,
//                   coulomb_friction} (booleans: what the controller's model contains),
//                   delay_samples, delay_compensation (boolean), solve_deadline_s (null when
//                   none), update_period_samples, seed, sample_time_s, horizon_s,
//                   duration_s, samples (CSV rows), hit_sample (n_d, null when waiting),
//                   achieved_position_m [3], achieved_velocity_mps [3], position_error_m [3],
//                   velocity_error_mps [3] (achieved − desired at n_d; null when waiting or
//                   when the run stopped before n_d), position_error_norm_m,
//                   velocity_error_norm_mps, max_torque_over_limit_nm (max over the run of
//                   |u| − τ_lim, 0 if never over), torque_limit_nm, min_joint_limit_margin_rad
//                   (min over samples and joints of the distance to the nearest limit, negative
//                   outside), solve_time_s (median per solve), solve_time_max_s,
//                   solve_time_total_s, solve_time_p50_s, solve_time_p99_s, missed_periods
//                   (mpc solves longer than the camera period N_up·T_s; with --solve-deadline-s
//                   their policies were not used), solves, failed_solves, policy_guard {refused_policies,
//                   kept_policies, hold_pose_entries, samples_holding_pose,
//                   first_policy_resolves (MPC: solves repeated for a refused first policy while
//                   the robot waits at rest), first_refusal (null
//                   when none)}, iterations_total, wall_time_s,
//                   firmware ("ideal"|"sil"|"pil"), sensor_noise (boolean), and with the firmware
//                   in the loop firmware_report {samples_in_fallback, samples_idle, fallbacks,
//                   estimation_rms_error and estimation_max_error {q_rad, dq_rad_per_s, theta_rad,
//                   dtheta_rad_per_s}, bytes_to_firmware, bytes_from_firmware, counters {every
//                   FirmwareCounters field}, max_instructions_per_step,
//                   median_instructions_per_step (PIL; 0 when not measured)}; `doggy pil`
//                   (command "pil") adds max_instructions_per_step and
//                   median_instructions_per_step at the top level too.
// - bat.png         3×3 panels in the style of thesis Fig. 5.4–5.6: rows joint positions (link q
//                   solid, motor θ dashed, deg), joint velocities (deg/s), torques (commanded u
//                   solid, produced τ_m dashed, ±τ_lim dotted; N m); columns yaw, pitch, roll; a
//                   vertical line at t_d; refused policies (orange circles) and the hold-pose
//                   fallback (a purple bar) on the torque panels' zero line; the title gives the
//                   task, the errors and the guard's counts. Drawn by
//                   gnuplot from bat.dat with bat.gp (kept for restyling).
//
// Exit status: kExitOk; kExitFailure when a solve failed or the plant failed (all outputs are
// written, summary.json's status names the failure) or a result cannot be written; kExitUsage
// for a bad option, parameter file, batting config or task, or a missing gnuplot — one line on
// the error stream, nothing written, no output folder created.

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include "command.hpp"
#include "common_options.hpp"
#include "task_options.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kBatDefaultOutDir = "doggy-out/bat";
inline const std::filesystem::path kPilDefaultOutDir = "doggy-out/pil";

struct BatOptions {
  CommonOptions common{robot::defaultParameterFile(), kBatDefaultOutDir};
  TaskOptions task;
  std::filesystem::path config_file;  ///< batting config; empty = problems::defaultBattingConfigFile()
  std::string solver = "tloc";
  std::string mode = "mpc";           ///< "mpc" (Pseudo Code 1) or "open-loop" (Pseudo Code 2)
  int delay_samples = 0;              ///< computation delay in samples (mpc)
  /// Predict the state over the delay and solve from it (ClosedLoopSettings::delay_compensation);
  /// on by default, no effect with --delay-samples 0.
  bool delay_compensation = true;
  /// mpc: the camera-period deadline (ClosedLoopSettings::solve_deadline_s); empty: none.
  std::optional<double> solve_deadline_s;
  std::string plant = "nominal";      ///< nominal, bearing, coriolis, bearing+coriolis
  bool model_damping = true;          ///< belt damping d_s in the controller's model
  bool model_friction = true;         ///< Coulomb friction μ_fm in the controller's model
  std::optional<double> duration_s;   ///< default: t_d + 1 s, or the horizon when waiting
  std::uint64_t seed = 1;             ///< plant sensor-noise seed (no effect without noise)
  std::string firmware = "ideal";     ///< "ideal" (no estimator), "sil" (the firmware core), "pil" (doggy pil)
  std::filesystem::path pil_image;    ///< pil: the firmware ELF; empty = m4FirmwareImage("doggy_fw_mps2_an386")
  std::string qemu = "qemu-system-arm";  ///< pil: the QEMU program
  bool sensor_noise = false;          ///< gyro white noise in the plant's sensors
  /// sil / pil: "stream" (GAINS every 20 ms) or "compiled-in" (the thesis' hard-coded gains,
  /// §5.5.4: ClosedLoopSettings::compiled_in_policy; pil default image doggy_fw_hardcoded)
  std::string gains = "stream";
};

/// Declares `bat` on `parent` and returns how to run it.
Subcommand addBatCommand(CLI::App& parent);

/// Declares `pil` (doggy bat with the firmware image in QEMU: firmware "pil") on `parent`.
Subcommand addPilCommand(CLI::App& parent);

/// Runs the task; errors and the progress log go to `streams.err`. Returns the exit status.
int runBat(const BatOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
