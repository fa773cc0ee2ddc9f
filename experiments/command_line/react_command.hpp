#pragma once
// `doggy react`: the sound reaction in closed loop (thesis §6.2; experiments/sound_reaction,
// docs/sound.md). N people at random bearings (all round, or within ±--people-within-deg), 3–6 m
// away, each clapping (--sound); the robot at rest localises the clap, turns toward the front candidate,
// listens to the same person's next clap, decides front or back and turns again if the person was
// behind. Each turn is a yaw goal (the batting problem's rest pose, no hit task) for the MPC
// (--solver) on the plant with the firmware loop (--firmware), through the policy guard. Writes
// trials.csv, summary.json and reaction.png into --out, as one output set.
//
// Exit status: kExitOk; kExitFailure when an output or a plot cannot be written; kExitUsage for a
// bad option, parameter file (or one without microphones) or batting config — one line on the
// error stream, nothing written.

#include <cstdint>
#include <filesystem>
#include <string>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

struct ReactOptions {
  CommonOptions common;
  int trials = 20;
  std::uint64_t seed = 1;
  std::string sound = "clap";
  double snr_dB = 20.0;
  double rt60_s = 0.3;
  double people_within_deg = 180.0;  ///< the people's bearings are uniform in ±this (180: all round)
  std::string solver = "tloc";
  std::string firmware = "ideal";
  std::filesystem::path config_file;  ///< empty = problems::defaultBattingConfigFile()
};

/// Declares `react` on `parent` and returns how to run it.
Subcommand addReactCommand(CLI::App& parent);

/// Runs `react`; errors and the log go to `streams.err`. Returns the exit status.
int runReact(const ReactOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
