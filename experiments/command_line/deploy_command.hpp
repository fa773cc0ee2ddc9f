#pragma once
// `doggy deploy`: plays a policy file (`doggy export`, policy_frames.hpp) on a microcontroller
// running the firmware, over a serial device — the robot's USB–UART adapter, or a pseudo-terminal
// or QEMU's `-serial pty` in tests. The firmware keeps its own 250 Hz clock, so deploy follows it:
//
//   1. wait for a STATE message (the device's sample counter n and mode; it must be idle);
//   2. send the CONFIG frame (the robot model the policy was computed for);
//   3. re-base the policy onto the device's samples, starting --lead-samples after n, and stream
//      its GAINS frames just in time (each frame once the device is within 2·N_up + 10
//      samples of it; the schedule holds 32), with a HEARTBEAT whenever nothing was sent for a
//      camera period (the firmware's link timeout counts silence), sending MODE schedule after the first;
//   4. once the last step has played, send MODE fallback: the firmware holds the rest pose
//      (thesis §5.5.4, footnote 3).
//
// Into --out: states.csv (every STATE received: sample, mode, fallback_reason, the 16 estimated
// states x_fb = (q_b1, q_b2, q1..q3, rates, θ1..θ3, θ̇1..θ̇3), pwm_1..3, brake_duty) and
// summary.json (command, doggy_version, status ("ok" or "failure"), message, device, baud,
// policy, steps, start_sample, frames_sent, bytes_sent, bytes_received, states_received,
// samples_in_schedule, samples_in_fallback, last_fallback_reason, counters {the firmware's}).
//
// Exit status: kExitOk when every step played in schedule mode; kExitFailure on a link failure
// (no STATE in time, the device hung up), a device that is not idle, or fallback while the
// policy played (the outputs say what happened); kExitUsage for a bad option, a policy file that
// fails its checks, or a device that cannot be opened (nothing is sent, nothing written).

#include <filesystem>

#include "command.hpp"

namespace doggy::experiments {

inline const std::filesystem::path kDeployDefaultOutDir = "doggy-out/deploy";

struct DeployOptions {
  std::filesystem::path port;          ///< required
  std::filesystem::path policy_file;   ///< required: policy.frames
  std::filesystem::path out_dir = kDeployDefaultOutDir;
  int baud = 2000000;                 ///< 921600 cannot carry 10 gain steps at 50 Hz (docs/link-protocol.md)
  int lead_samples = 25;               ///< 100 ms from the first STATE to the policy's first step
  double state_timeout_s = 2.0;        ///< silence from the device that ends the deploy
};

Subcommand addDeployCommand(CLI::App& parent);
int runDeploy(const DeployOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
