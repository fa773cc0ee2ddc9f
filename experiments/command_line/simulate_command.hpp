#pragma once
// `doggy simulate`: open-loop simulation of the plant (thesis §5.5) driven by a built-in pwm
// excitation or a pwm profile file, with the results written into --out:
//
// - config.yaml     every option value as resolved (defaults included), the derived run facts
//                   (sample time, samples) and the full robot parameters (formatParameters).
// - simulation.csv  a header line, then one row per 4 ms sample from t = 0 (the row of the
//                   initial state included): time_s; the state in the bearing layout of
//                   eq. (3.19) q_b1_rad, q_b2_rad, q1_rad…q3_rad, dq_b1_rad_per_s…dq3_rad_per_s,
//                   theta1_rad…theta3_rad, dtheta1_rad_per_s…dtheta3_rad_per_s (bearing
//                   columns stay 0 with --model rigid); pwm_command_1..3 (the command held over
//                   the sample interval that ends at time_s, 0 in the first row);
//                   pwm_applied_1..3, current_1..3_A, motor_torque_1..3_Nm, power_W, brake_duty
//                   (at time_s, after the current limitation); encoder_counts_1..3 and
//                   gyro_body_x/y/z_rad_per_s, gyro_head_x/y/z_rad_per_s (sensor readings at
//                   time_s). Joint/motor index 1, 2, 3 = yaw, pitch, roll. Doubles as %.9g.
// - log.csv         the calibration log (calibration_log_csv.hpp, docs/calibration.md): per
//                   sample the encoder counts and gyro readings at time_s, the pwm held from
//                   time_s to the next row (0 in the last), the currents, and the true states.
// - summary.json    keys, in this order:
//     command ("simulate"), doggy_version, status ("ok" or the plant status string, e.g. the
//     text of kSolverFailure), message (the plant's detail when status is not "ok", else ""),
//     input (excitation name or profile file), amplitude_pwm (null for a file), model
//     ("rigid"|"bearing"), effects {coriolis, static_friction, sensor_noise} (booleans), seed,
//     sample_time_s, samples (CSV rows, t = 0 included), duration_s (simulated time, s),
//     max_abs_q_rad [yaw, pitch, roll], joint_lower_limit_rad [3], joint_upper_limit_rad [3],
//     joint_limit_fraction [3] (max over samples of |q| divided by the limit on q's side of
//     zero; above 1 means the joint left its range), within_joint_limits (boolean),
//     peak_current_A [3] (largest |I| seen by the plant, between samples too), current_limit_A,
//     max_bearing_deflection_rad (largest |q_b1| or |q_b2|; 0 with the rigid model),
//     final_energy_J (mechanical energy of the last state), wall_time_s (wall-clock time of
//     the simulation loop, s), realtime_factor (duration_s / wall_time_s).
// - simulation.png  2×3 panels in the style of thesis Fig. 4.8: columns yaw, pitch, roll; top
//                   row positions (link q solid, motor θ dashed) in degrees, bottom row
//                   velocities in deg/s, over time in s. Drawn by gnuplot from simulation.dat
//                   with simulation.gp (kept for restyling).
//
// Exit status: kExitOk; kExitFailure when the plant reports a failure (the samples up to it are
// written, summary.json's status names it) or a result cannot be written; kExitUsage for a bad
// option, parameter file or profile file or a missing gnuplot — one line on the error stream,
// nothing written, no output folder created.

#include <cstdint>
#include <filesystem>
#include <string>

#include "command.hpp"
#include "common_options.hpp"
#include "pwm_input.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kSimulateDefaultOutDir = "doggy-out/simulate";

struct SimulateOptions {
  CommonOptions common{robot::defaultParameterFile(), kSimulateDefaultOutDir};
  PwmInputRequest input;
  std::string model = "bearing";  ///< "rigid" (12 states) or "bearing" (16 states)
  bool coriolis = true;           ///< Coriolis terms in the plant (a model mismatch)
  bool static_friction = false;   ///< Stribeck break-away friction in the plant
  bool sensor_noise = true;       ///< gyro white noise
  std::uint64_t seed = 1;         ///< sensor-noise seed
};

/// Declares `simulate` on `parent` and returns how to run it.
Subcommand addSimulateCommand(CLI::App& parent);

/// Runs the simulation; errors and the progress log go to `streams.err`. Returns the exit
/// status (see above).
int runSimulate(const SimulateOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
