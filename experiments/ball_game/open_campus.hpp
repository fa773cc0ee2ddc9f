#pragma once
// The Open Campus day in simulation (thesis §6.1; `doggy reproduce open-campus`): the ball game
// outdoors beside a sidewalk, the audience all round the robot, children and adults throwing
// from 3 m to 10 m, leaves in the cameras' view. The scenario changes the shipped ball file's
// throw ranges and the game's scene (the numbers are below, in open_campus.cpp, and in
// docs/reproduce.md); the report sets the simulation's figures beside the thesis' account.

#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "doggy/ball/ball_parameters.hpp"
#include "game_throw.hpp"

namespace doggy::experiments {

/// The default number of throws of `doggy reproduce open-campus`.
inline constexpr int kOpenCampusThrows = 200;

struct OpenCampusScenario {
  ball::BallParameters ball;  ///< the throws of the day
  GameSettings game;          ///< the clutter scene
};

/// The day's throws and scene, from the shipped ball file and the game's defaults.
OpenCampusScenario openCampusScenario(const ball::BallParameters& shipped, const GameSettings& defaults);

/// report.md: the scenario, the game's figures (gameFigures' keys) beside the thesis' account.
std::string openCampusReport(const OpenCampusScenario& scenario, const nlohmann::ordered_json& figures,
                             std::uint64_t seed, double wall_time_s);

}  // namespace doggy::experiments
