#pragma once
// The sweep config file of `doggy sweep` (docs/sweeps.md is the user's description) and the
// evaluation list it defines. Pure: no I/O beyond reading the config and its task-set files.
//
//   design:                  # required
//     type: latin-hypercube  # grid | random | latin-hypercube
//     n: 200                 # random / latin-hypercube: number of points (not with grid)
//     seed: 1                # random / latin-hypercube: the generator's seed (not with grid)
//   parameters:              # required, may be []: what the design varies
//     - name: w_p            # one of sweptParameterNames()
//       range: [1.0e5, 1.0e8]  # random / latin-hypercube: the interval …
//       scale: log           #   … drawn uniformly in linear (default) or log scale
//     - name: torque_barrier_shape
//       values: [power, cosh]  # grid: these values; random / LHS: drawn from them uniformly
//   evaluation: bench        # optional: bench (default) or game, what one evaluation is (below)
//   tasks: [default]         # bench (required): task-set files (relative to this file) or "default"
//   game:                    # game (required): the throws every point plays
//     throws: 20             #   throws per evaluation, in [1, 100000]
//     seed: 1                #   the throws', camera phases' and candidate noise's seed
//     scene: plain           #   optional: plain (default) or clutter, the candidate model's scene
//     ball: FILE             #   optional: the ball and throw file, default robot/ball/ball.yaml
//   plants: [nominal]        # required: plant variants (plant_variant.hpp)
//   solvers: [tloc]          # required: registered solver names
//   mode: open-loop          # bench, optional: open-loop (Pseudo Code 2, default) or mpc
//   repeats: 1               # bench, optional: solves per evaluation (bench_run.hpp), default 1
//   batting_config: FILE     # optional: the base batting config, default problems/batting.yaml
//
// What one evaluation is: `bench` solves one task and runs it in the plant as `doggy bench` does
// (bench_run.hpp); `game` plays the game's throws as `doggy play --perception model` does
// (experiments/ball_game), the same throws for every point, and its metrics are the game's
// figures (hit rate, landing error, …: docs/game.md). A game is always the MPC with the ideal
// firmware.
//
// Points: grid = the Cartesian product of the values lists, the first parameter varying
// slowest; random = every coordinate uniform, point after point; latin-hypercube = per parameter
// a random permutation of the n strata, each point uniform inside its stratum. The generator is
// std::mt19937_64 (its sequence is fixed by the standard) with its own uniform and shuffle, so a
// seed gives the same points on every platform. Integer parameters (substeps, iterations) draw
// uniformly among the integers of their range; the horizon is rounded to whole samples.
//
// Evaluations: points × task sets × tasks × plants × solvers (bench) or points × plants ×
// solvers (game), in that nesting (the last varies fastest); identical settings (e.g. a random design over a short list of values) are one
// evaluation. Each evaluation's settings are one canonical JSON object (sorted keys, shortest
// round-trip numbers) and its key is the FNV-1a 64-bit hash of that text in 16 hex digits.
//
// Errors are SweepConfigError, one line naming the file and the key path.

#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "closed_loop.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/problems/task_set.hpp"
#include "doggy/robot/parameters.hpp"
#include "doggy/robot/yaml_schema.hpp"
#include "doggy/solvers/solver.hpp"

namespace doggy::experiments {

class SweepConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class SweepDesign { kGrid, kRandom, kLatinHypercube };
/// "grid", "random", "latin-hypercube".
const char* toString(SweepDesign design);

/// The names a sweep can vary, in the order docs/sweeps.md lists them: w_p, w_v, w_pr, w_vr,
/// t_m, terminal_scale, w_u, w_vib, joint_barrier_weight, joint_barrier_shape, gamma_x, alpha,
/// torque_barrier_shape, gamma_u, delta, horizon_s, substeps, iterations.
const std::vector<std::string>& sweptParameterNames();

struct SweptParameter {
  std::string name;
  /// The listed values (numbers, or shape names); empty when a range is given.
  std::vector<nlohmann::json> values;
  std::optional<std::array<double, 2>> range;  ///< [low, high], low ≤ high
  bool log_scale = false;
};

struct SweepTaskSet {
  std::string name;             ///< "default" or the file as written in the config
  std::filesystem::path file;   ///< resolved
  problems::TaskSet tasks;
};

/// What one evaluation is (see the top of this file).
enum class EvaluationKind { kBench, kGame };
/// "bench", "game".
const char* toString(EvaluationKind kind);

/// The `game` section: the throws every point of a game sweep or tuning plays.
struct SweepGame {
  int throws = 20;
  std::uint64_t seed = 1;
  std::string scene = "plain";      ///< plain | clutter: the measured candidate model of that scene
  std::filesystem::path ball_file;  ///< the ball and its throws (resolved; the shipped one by default)
  std::string ball_file_hash;       ///< stableHash of the ball file's text (the sweep's identity)
  /// `doggy tune` only: the seed of the held-out throws the result is judged on.
  std::optional<std::uint64_t> held_out_seed;
};

struct SweepConfig {
  std::filesystem::path file;
  EvaluationKind evaluation = EvaluationKind::kBench;
  SweepGame game;             ///< with EvaluationKind::kGame
  SweepDesign design = SweepDesign::kGrid;
  int points = 0;             ///< n (random / latin-hypercube)
  std::uint64_t seed = 0;     ///< random / latin-hypercube
  std::vector<SweptParameter> parameters;
  std::vector<SweepTaskSet> task_sets;  ///< bench only (empty for a game)
  std::vector<std::string> plants;
  std::vector<std::string> solvers;
  ClosedLoopMode mode = ClosedLoopMode::kOpenLoop;
  int repeats = 1;
  std::filesystem::path batting_config_file;
  problems::BattingConfig base_config;
};

/// Reads and checks a sweep config: every key, every value of a parameter (each applied to the
/// base config and checked as the batting config loader checks it), the task sets against
/// `parameters` and the base config. Throws SweepConfigError (also for the batting config's and
/// the task sets' own errors, with their messages).
SweepConfig loadSweepConfig(const std::filesystem::path& file, const robot::RobotParameters& parameters);
/// The same from text; relative paths are taken from `base_folder`.
SweepConfig parseSweepConfig(const std::string& yaml_text, const std::string& source_name,
                             const std::filesystem::path& base_folder, const robot::RobotParameters& parameters);

/// One point of the design: the swept values by name and what they resolve to.
struct SweepPoint {
  nlohmann::json values = nlohmann::json::object();  ///< name → number or shape name
  problems::BattingConfig config;
  solvers::SolverOverrides overrides;
};

/// The design's points, in design order.
std::vector<SweepPoint> designPoints(const SweepConfig& config, const robot::RobotParameters& parameters);

struct SweepEvaluation {
  std::size_t index = 0;  ///< position in the evaluation list (the shard rule uses it)
  std::size_t point = 0, task_set = 0, task = 0, plant = 0, solver = 0;
  std::string settings_json;  ///< canonical
  std::string key;            ///< stableHash(settings_json)
};

/// The evaluation list (see the top of this file), every bench evaluation checked by
/// validateClosedLoop with its point's config and solver settings (SweepConfigError naming the
/// point, task and solver otherwise; a game's settings are checked by the game's runner).
std::vector<SweepEvaluation> sweepEvaluations(const SweepConfig& config, const std::vector<SweepPoint>& points,
                                              const robot::RobotParameters& parameters);

/// The closed-loop settings of one evaluation (its solver, iteration override, mode, plant;
/// open loop over the point's horizon; a game's: the MPC, the duration set per throw).
ClosedLoopSettings evaluationSettings(const SweepConfig& config, const SweepPoint& point,
                                      const SweepEvaluation& evaluation);

/// What identifies the sweep, as canonical JSON: the design and its parameters, the evaluation
/// kind, the task sets' tasks or the game's throws, plants, solvers, mode, repeats, the base batting config and the robot parameters'
/// hash. Stored in the database's meta so a database of another sweep is refused.
std::string sweepDescription(const SweepConfig& config, const robot::RobotParameters& parameters);

/// FNV-1a 64-bit hash of `text`, 16 lower-case hex digits.
std::string stableHash(std::string_view text);

// --- for `doggy tune` (tune_config.hpp): the same parameters, read and resolved alike -------------

/// Reads the keys a file adds to the sweep schema; the base folder resolves relative paths.
using ExtraConfigKeys = std::function<void(robot::yaml::Keys&, const std::filesystem::path& base_folder)>;
/// A file of the sweep schema without `design` (its parameters are read as a random design's:
/// ranges, or values), with the keys `read_extra` reads from the same mapping; unknown keys fail
/// as in a sweep config. `kind` names the file in messages. Throws SweepConfigError.
SweepConfig parseSweepConfigWithoutDesign(const std::string& yaml_text, const std::string& source_name,
                                          const std::filesystem::path& base_folder,
                                          const robot::RobotParameters& parameters, const ExtraConfigKeys& read_extra,
                                          const robot::yaml::FileKind& kind);
/// Whether `name` is a real-valued parameter (not substeps, iterations or a barrier shape).
bool isRealSweptParameter(const std::string& name);
/// The value of real-valued parameter `name` in `config` (std::invalid_argument otherwise).
double sweptRealValue(const problems::BattingConfig& config, const std::string& name);
/// The value of a parameter at the unit coordinate u (clamped into [0, 1]), as a random design
/// draws it: linear or log in its range, the horizon rounded to whole samples.
nlohmann::json sweptValueAt(const SweptParameter& parameter, double u, double sample_time_s);
/// The inverse for a ranged parameter: the unit coordinate of `value`, clamped into [0, 1].
double unitCoordinateOf(const SweptParameter& parameter, double value);
/// The point with these values (in config.parameters order), as a design makes it.
SweepPoint sweepPointOf(const SweepConfig& config, const std::vector<nlohmann::json>& values);

}  // namespace doggy::experiments
