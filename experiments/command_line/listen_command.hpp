#pragma once
// `doggy listen`: the sound localisation of thesis §6.2 (experiments/sound_reaction, docs/sound.md).
//   --wav FILE    a two-channel recording (left, right) through the localiser in audio blocks:
//                 angles.csv (one row per sound), summary.json, angles.png (angle against time);
//   --scene       N synthetic scenes (--trials, --snr-db, --rt60-s, --seed, --sound): one sound
//                 from 3–6 m all round the robot in a shoebox room, the yaw random; angles.csv (one
//                 row per trial: truth, estimate, error), summary.json, estimate_vs_truth.png and,
//                 with --snr-sweep A:B:STEP, the same trials at each SNR and error_vs_snr.png.
//
// Exit status: kExitOk; kExitFailure when an output or a plot cannot be written; kExitUsage for a
// bad option, WAV file (unreadable, mono, empty, silent, clipped) or parameter file (or one
// without microphones), or speech without espeak-ng — one line on the error stream, nothing
// written. No sound found in a file is an outcome (no rows), not an error.

#include <cstdint>
#include <filesystem>
#include <string>

#include "command.hpp"
#include "common_options.hpp"

namespace doggy::experiments {

struct ListenOptions {
  CommonOptions common;
  std::filesystem::path wav_file;  ///< --wav; empty with --scene
  bool scene = false;
  int trials = 100;
  double snr_dB = 10.0;
  double rt60_s = 0.3;
  std::uint64_t seed = 1;
  std::string sound = "clap";
  std::string snr_sweep;  ///< "A:B:STEP" in dB; empty: none
};

/// Declares `listen` on `parent` and returns how to run it.
Subcommand addListenCommand(CLI::App& parent);

/// Runs `listen`; errors and the log go to `streams.err`. Returns the exit status.
int runListen(const ListenOptions& options, const CommandStreams& streams);

}  // namespace doggy::experiments
