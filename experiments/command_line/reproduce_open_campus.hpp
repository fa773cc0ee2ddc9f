#pragma once
// `doggy reproduce open-campus` (thesis §6.1): the ball game of experiments/ball_game with the
// scenario of open_campus.hpp — the audience all round the robot, throws from 3 m to 10 m, the
// clutter scene — played on every core; report.md sets its figures beside the thesis' account of
// the day. Files: report.md, summary.json (command, name, doggy_version, status, seed, throws,
// then the keys of `doggy play`'s summary: docs/game.md), throws.csv (doggy play's columns),
// hit_map.png, landing.png, prediction_error.png (with .dat and .gp).

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <spdlog/logger.h>

#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::experiments {

struct OpenCampusRun {
  robot::RobotParameters parameters;  ///< with the camera rig
  problems::BattingConfig config;
  std::filesystem::path ball_file;
  std::uint64_t seed = 1;
  int throws = 0;
  std::string status_name;  ///< summary.json's "name"
};

/// The files open-campus writes (its output set's names).
std::vector<std::string> openCampusOutputs();

/// Plays the day into `out_dir`; returns whether the game had no divergence. Throws
/// ball::BallFileError, OutputError, PlotError.
bool reproduceOpenCampus(const OpenCampusRun& run, const std::filesystem::path& out_dir, spdlog::logger& log);

}  // namespace doggy::experiments
