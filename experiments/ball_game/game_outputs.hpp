#pragma once
// What `doggy play` leaves (docs/game.md has every column and key): throws.csv, one row per throw;
// the game's figures for summary.json; and the three plots: the hit map on the head sphere, the
// landing scatter around the target, the prediction error against the time to impact.

#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "csv_writer.hpp"
#include "game_throw.hpp"
#include "plot.hpp"

namespace doggy::experiments {

std::vector<std::string> gameThrowColumns();
void writeGameThrowRow(CsvWriter& csv, const ThrowOutcome& outcome);

/// The landing error a rebound must stay within to count as returned, m (the 0.5 m).
inline constexpr double kLandingWithin_m = 0.5;

/// The figures of a game: throws, reachable_throws, hit_rate, … (docs/game.md).
nlohmann::ordered_json gameFigures(const std::vector<ThrowOutcome>& outcomes, double camera_period_s);

/// solvers.csv (`doggy play --solvers`): one row per solver on the same throws.
std::vector<std::string> solverTableColumns();
void writeSolverRow(CsvWriter& csv, const std::string& solver, std::optional<double> deadline_s,
                    const std::vector<ThrowOutcome>& outcomes, const nlohmann::ordered_json& figures,
                    double wall_time_s);

/// The perception measured against the truth over every frame of every throw (docs/game.md,
/// "The candidate model, measured"): frames, false_candidates_per_frame, and with images
/// (`images`) whole_ball_images, ball_miss_rate, centroid_rms_x_px, centroid_rms_y_px (null
/// for the candidate model, whose centroid noise and misses are its settings).
nlohmann::ordered_json perceptionMeasured(const std::vector<ThrowOutcome>& outcomes, bool images);

/// hit_map.png: the contact point on the head sphere, in the head's tangent plane (the offset of
/// the contact normal from the head's radial direction), hits of reachable and other throws.
PlotData hitMapData(const std::vector<ThrowOutcome>& outcomes);
PngPlot hitMapPlot(const std::string& title);
/// landing.png: the landing points relative to the target, in the target's frame (towards the
/// robot, sideways), with the 0.5 m circle.
PlotData landingData(const std::vector<ThrowOutcome>& outcomes);
PngPlot landingPlot(const std::string& title);
/// prediction_error.png: median and p95 of the predicted hit point's error against the time to
/// the true impact, over every frame of every throw.
PlotData gamePredictionErrorData(const std::vector<ThrowOutcome>& outcomes);
PngPlot gamePredictionErrorPlot(const std::string& title);

}  // namespace doggy::experiments
