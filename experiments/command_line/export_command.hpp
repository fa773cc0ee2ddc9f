#pragma once
// `doggy export`: solves one batting task from rest with any registered solver and writes its
// policy for the firmware (solvers/firmware_export.hpp) into --out:
//
// - policy.frames   (--format frames, the default) the link's frames as on the wire: a CONFIG
//                   frame with the robot model, then GAINS frames of 2·N_up steps whose samples
//                   count from 0 (policy_frames.hpp); `doggy deploy` plays it on a device.
// - doggy_config.h, doggy_gains.h   (--format header) C++ headers the firmware compiles in: the
//                   configuration as `doggy::fw::FirmwareConfig compiledInConfig()` and every
//                   step as `static const doggy::fw::GainStep doggy_gains[N]` (the thesis'
//                   hard-coded-gain experiment, §5.5.4). Floats are exact (hexadecimal).
// - policy.csv      always: one row per step n: step, u_ff_1..3_Nm, K_<i>_<j> (row i = motor,
//                   column j = control-state entry 1..12 of (q, q̇, θ, θ̇)), x_ref_1..12, as
//                   float32 — what the firmware plays.
// - summary.json    command, doggy_version, status (the solver's, or "policy refused"), message,
//                   solver, task, format, policy_guard {verdict ("accepted" or the refusal),
//                   joint_excess_rad, feed_forward_max_Nm} (when the solver gave a policy),
//                   steps, sample_time_s, files [names], bytes (of policy.frames or the headers),
//                   predicted_cost, predicted_position_error_m (the plan's, at t_d).
//
// The policy guard (solvers/policy_guard.hpp) holds every step to its tight bounds, since the
// firmware plays the whole policy: a policy that leaves the joint range by its own prediction or
// commands feed-forward beyond 10 τ_lim is not exported.
//
// Exit status: kExitOk; kExitFailure when the solver returned no policy or the guard refused it
// (summary.json says why; no policy file is written) or an output cannot be written; kExitUsage for a bad option,
// parameter file, batting config or task.

#include <filesystem>
#include <string>

#include "command.hpp"
#include "common_options.hpp"
#include "task_options.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kExportDefaultOutDir = "doggy-out/export";

struct ExportOptions {
  CommonOptions common{robot::defaultParameterFile(), kExportDefaultOutDir};
  TaskOptions task;
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
  std::string solver = "tloc-ls";
  std::string format = "frames";      ///< "frames" or "header"
};

Subcommand addExportCommand(CLI::App& parent);
int runExport(const ExportOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
