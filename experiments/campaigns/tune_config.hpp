#pragma once
// The tune file of `doggy tune` (docs/tuning.md is the user's description) and the objective it
// minimises. Pure: no I/O beyond reading the file and its task sets.
//
// The file is a sweep config (sweep_config.hpp, docs/sweeps.md) without `design`: the same
// `parameters` (each with a `range` of a real-valued setting, linear or log scale: NLopt searches
// the unit cube of these ranges), `evaluation`, `tasks` (the training task sets) or `game` (the
// training throws), `plants`, `solvers`, `mode`, `repeats` and `batting_config` (the start: the
// weights the tuning is compared with), plus
//
//   held_out: [held-out.csv]   # bench, required: task sets the result is judged on, never tuned on
//                              # (a game's held-out throws are game.held_out_seed's, required there)
//   tuning:                    # required
//     algorithm: bobyqa        # bobyqa | cobyla | nelder-mead | global (NLopt's LN_BOBYQA,
//                              #   LN_COBYLA, LN_NELDERMEAD, GN_CRS2_LM)
//     max_evaluations: 60      # objective evaluations, in [1, 100000]
//     seed: 1                  # optional: the global algorithm's random seed (default 1)
//   objective:                 # optional; these are the defaults
//     position_scale_m: 0.001      # s_p
//     velocity_scale_mps: 0.01     # s_v
//     torque_penalty_per_Nm: 1.0   # c_u
//     joint_penalty_per_rad: 1000  # c_q
//     miss_position_m: 0.1         # |Δp| scored for a run that did not succeed
//     miss_velocity_mps: 1.0       # |Δv| scored for it
//
// The objective of a weight set is the mean over the evaluations (task × plant × solver, each run
// as `doggy bench` runs it: bench_run.hpp) of
//
//   j = |Δp| / s_p + |Δv| / s_v + c_u · τ_over + c_q · q_over
//
// with |Δp|, |Δv| the plant's hit errors at t_d, τ_over the largest commanded torque over τ_lim
// (N m) and q_over the largest joint-limit violation (rad) of the plant run. With the defaults a
// millimetre of position error, a centimetre per second of velocity error, a newton metre over
// the torque limit and a milliradian past a joint limit each cost 1.
//
// With `evaluation: game` the objective of a weight set is, over its games (plant × solver, each
// the game's throws as `doggy play --perception model` plays them) pooled into one tally,
//
//   j = (1 − hit_rate) / s_h + median_landing_error_m / s_l + c_d · divergences / throws
//
// with the game's figures (docs/game.md), and these `objective` keys (the defaults):
//     miss_rate_scale: 0.01     # s_h: a percent of the reachable throws missed costs 1
//     landing_scale_m: 0.01     # s_l: a centimetre of median landing error costs 1
//     divergence_penalty: 1000  # c_d: per diverged throw over the throws (1 in 100 costs 10)
//     no_landing_error_m: 4.0   # the landing error scored for a game without a landing (the
//                               # target is 4 m away); no reachable throw scores hit_rate 0
//
// Errors are TuneConfigError, one line naming the file and the key path.

#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_run.hpp"
#include "sweep_config.hpp"

namespace doggy::experiments {

class TuneConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class TuneAlgorithm { kBobyqa, kCobyla, kNelderMead, kGlobal };
/// "bobyqa", "cobyla", "nelder-mead", "global".
const char* toString(TuneAlgorithm algorithm);

struct TuneObjectiveWeights {
  double position_scale_m = 1e-3;
  double velocity_scale_mps = 1e-2;
  double torque_penalty_per_Nm = 1.0;
  double joint_penalty_per_rad = 1e3;
  double miss_position_m = 0.1;
  double miss_velocity_mps = 1.0;
};

struct TuneGameObjectiveWeights {
  double miss_rate_scale = 0.01;
  double landing_scale_m = 0.01;
  double divergence_penalty = 1000.0;
  double no_landing_error_m = 4.0;
};

struct TuneConfig {
  /// parameters (all ranged, real-valued), tasks (training), plants, solvers, mode, repeats,
  /// the base batting config.
  SweepConfig search;
  std::vector<SweepTaskSet> held_out;
  TuneAlgorithm algorithm = TuneAlgorithm::kBobyqa;
  int max_evaluations = 0;
  std::uint64_t seed = 1;
  TuneObjectiveWeights objective;          ///< bench
  TuneGameObjectiveWeights game_objective;  ///< game
};

/// Reads and checks a tune file (see the top of this file). Throws TuneConfigError.
TuneConfig loadTuneConfig(const std::filesystem::path& file, const robot::RobotParameters& parameters);
/// The same from text; relative paths are taken from `base_folder`.
TuneConfig parseTuneConfig(const std::string& yaml_text, const std::string& source_name,
                           const std::filesystem::path& base_folder, const robot::RobotParameters& parameters);

/// j of one evaluation (see the top of this file).
double evaluationObjective(const BenchRow& row, const TuneObjectiveWeights& weights);
/// j of one game, from its figures (gameFigures of experiments/ball_game: hit_rate,
/// median_landing_error_m, divergences, throws; see the top of this file).
double gameObjective(const nlohmann::json& figures, const TuneGameObjectiveWeights& weights);

}  // namespace doggy::experiments
