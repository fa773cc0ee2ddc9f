#include "tune_config.hpp"

#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "bench_run.hpp"
#include "doggy/robot/yaml_schema.hpp"

namespace doggy::experiments {
namespace {

using robot::yaml::Field;
using robot::yaml::Keys;

constexpr robot::yaml::FileKind kFileKind{"tune file", "YAML document"};
// A bound that keeps a typo from starting a tuning of days, not a limit of the method.
constexpr int kMaxEvaluations = 100000;

struct Extra {
  std::vector<std::string> held_out_names;
  TuneAlgorithm algorithm = TuneAlgorithm::kBobyqa;
  int max_evaluations = 0;
  std::uint64_t seed = 1;
  TuneObjectiveWeights objective;
  TuneGameObjectiveWeights game_objective;
};

TuneAlgorithm algorithmOf(const Field& field) {
  const std::string name = field.text();
  if (name == "bobyqa") return TuneAlgorithm::kBobyqa;
  if (name == "cobyla") return TuneAlgorithm::kCobyla;
  if (name == "nelder-mead") return TuneAlgorithm::kNelderMead;
  if (name == "global") return TuneAlgorithm::kGlobal;
  field.fail(fmt::format("expected bobyqa, cobyla, nelder-mead or global, got '{}'", name));
}

void readHeldOut(Keys& keys, Extra& extra, bool game) {
  if (game) {
    if (const std::optional<Field> held_out = keys.optional("held_out")) {
      held_out->fail("not with evaluation: game (the held-out throws are game.held_out_seed's)");
    }
    return;
  }
  const Field held_out = keys["held_out"];
  for (const Field& element : held_out.elements("a list of task-set files")) {
    std::string name = element.text();
    for (const std::string& other : extra.held_out_names) {
      if (other == name) element.fail(fmt::format("'{}' is listed twice", name));
    }
    extra.held_out_names.push_back(std::move(name));
  }
  if (extra.held_out_names.empty()) held_out.fail("expected at least one task set");
}

void readTuning(Keys& keys, Extra& extra) {
  keys["tuning"].mapping([&extra](Keys& tuning) {
    extra.algorithm = algorithmOf(tuning["algorithm"]);
    const Field count = tuning["max_evaluations"];
    const double evaluations = count.number(1.0, kMaxEvaluations);
    if (std::floor(evaluations) != evaluations) count.fail("expected an integer");
    extra.max_evaluations = static_cast<int>(evaluations);
    if (const std::optional<Field> seed_field = tuning.optional("seed")) {
      const double seed = seed_field->number(0.0, 9007199254740992.0);  // 2^53: every integer exact
      if (std::floor(seed) != seed) seed_field->fail("expected a non-negative integer");
      extra.seed = static_cast<std::uint64_t>(seed);
    }
    return 0;
  });
}

/// The objective's weights: a bench tuning's or a game tuning's keys (the other kind's fail as
/// unknown keys).
void readObjective(Keys& keys, Extra& extra, bool game) {
  const std::optional<Field> objective = keys.optional("objective");
  if (!objective) return;
  objective->mapping([&extra, game](Keys& weights) {
    const auto read = [&weights](const char* key, double& value, robot::yaml::Range range) {
      if (const std::optional<Field> field = weights.optional(key)) value = field->number(range);
    };
    if (game) {
      TuneGameObjectiveWeights& w = extra.game_objective;
      read("miss_rate_scale", w.miss_rate_scale, robot::yaml::Range::kPositive);
      read("landing_scale_m", w.landing_scale_m, robot::yaml::Range::kPositive);
      read("divergence_penalty", w.divergence_penalty, robot::yaml::Range::kNonNegative);
      read("no_landing_error_m", w.no_landing_error_m, robot::yaml::Range::kNonNegative);
      return 0;
    }
    TuneObjectiveWeights& w = extra.objective;
    read("position_scale_m", w.position_scale_m, robot::yaml::Range::kPositive);
    read("velocity_scale_mps", w.velocity_scale_mps, robot::yaml::Range::kPositive);
    read("torque_penalty_per_Nm", w.torque_penalty_per_Nm, robot::yaml::Range::kNonNegative);
    read("joint_penalty_per_rad", w.joint_penalty_per_rad, robot::yaml::Range::kNonNegative);
    read("miss_position_m", w.miss_position_m, robot::yaml::Range::kNonNegative);
    read("miss_velocity_mps", w.miss_velocity_mps, robot::yaml::Range::kNonNegative);
    return 0;
  });
}

void readExtra(Keys& keys, Extra& extra) {
  // The sweep schema reads `evaluation` itself (and checks it); its kind decides the keys here.
  const std::optional<Field> kind = keys.optional("evaluation");
  const bool game = kind && kind->text() == "game";
  readHeldOut(keys, extra, game);
  readTuning(keys, extra);
  readObjective(keys, extra, game);
}

}  // namespace

const char* toString(TuneAlgorithm algorithm) {
  switch (algorithm) {
    case TuneAlgorithm::kBobyqa: return "bobyqa";
    case TuneAlgorithm::kCobyla: return "cobyla";
    case TuneAlgorithm::kNelderMead: return "nelder-mead";
    case TuneAlgorithm::kGlobal: return "global";
  }
  return "?";
}

TuneConfig parseTuneConfig(const std::string& yaml_text, const std::string& source_name,
                           const std::filesystem::path& base_folder, const robot::RobotParameters& parameters) {
  Extra extra;
  TuneConfig config;
  try {
    config.search = parseSweepConfigWithoutDesign(
        yaml_text, source_name, base_folder, parameters,
        [&extra](Keys& keys, const std::filesystem::path&) { readExtra(keys, extra); }, kFileKind);
  } catch (const SweepConfigError& error) {
    throw TuneConfigError(error.what());
  }
  // NLopt searches a box of real numbers: every parameter needs a range of a real setting.
  for (std::size_t i = 0; i < config.search.parameters.size(); ++i) {
    const SweptParameter& p = config.search.parameters[i];
    if (!isRealSweptParameter(p.name)) {
      throw TuneConfigError(fmt::format("{}: parameters[{}]: {} is not real-valued; tune searches real settings only",
                                        source_name, i, p.name));
    }
    if (!p.range) throw TuneConfigError(fmt::format("{}: parameters[{}]: tune needs a range, not values", source_name, i));
    if (!((*p.range)[0] < (*p.range)[1])) {
      throw TuneConfigError(fmt::format("{}: parameters[{}]: the range of {} is empty", source_name, i, p.name));
    }
  }
  if (config.search.parameters.empty()) throw TuneConfigError(fmt::format("{}: parameters: nothing to tune", source_name));
  for (std::size_t i = 0; i < extra.held_out_names.size(); ++i) {
    SweepTaskSet set;
    set.name = extra.held_out_names[i];
    set.file = set.name == "default" ? defaultTaskSetFile() : base_folder / set.name;
    for (const SweepTaskSet& training : config.search.task_sets) {
      if (training.file == set.file) {
        throw TuneConfigError(fmt::format("{}: held_out[{}]: '{}' is a training task set too", source_name, i, set.name));
      }
    }
    try {
      set.tasks = problems::loadTaskSet(set.file, parameters, config.search.base_config);
    } catch (const problems::TaskSetError& error) {
      throw TuneConfigError(fmt::format("{}: held_out[{}]: {}", source_name, i, error.what()));
    }
    config.held_out.push_back(std::move(set));
  }
  config.algorithm = extra.algorithm;
  config.max_evaluations = extra.max_evaluations;
  config.seed = extra.seed;
  config.objective = extra.objective;
  config.game_objective = extra.game_objective;
  return config;
}

TuneConfig loadTuneConfig(const std::filesystem::path& file, const robot::RobotParameters& parameters) {
  const std::string text =
      robot::yaml::rethrowAs<TuneConfigError>([&file] { return robot::yaml::readFile(file, kFileKind); });
  return parseTuneConfig(text, file.string(), file.parent_path(), parameters);
}

double evaluationObjective(const BenchRow& row, const TuneObjectiveWeights& w) {
  const auto finiteOr = [](double value, double otherwise) { return std::isfinite(value) ? value : otherwise; };
  const double position_m = row.success ? finiteOr(row.position_error_m, w.miss_position_m) : w.miss_position_m;
  const double velocity_mps = row.success ? finiteOr(row.velocity_error_mps, w.miss_velocity_mps) : w.miss_velocity_mps;
  return position_m / w.position_scale_m + velocity_mps / w.velocity_scale_mps +
         w.torque_penalty_per_Nm * finiteOr(row.plant_torque_over_limit_Nm, 0.0) +
         w.joint_penalty_per_rad * finiteOr(row.plant_joint_violation_rad, 0.0);
}

}  // namespace doggy::experiments

namespace doggy::experiments {

namespace {
/// A figure of gameFigures, NaN when it is null (no reachable throw, no landing) or missing.
double gameFigure(const nlohmann::json& figures, const char* key) {
  const auto found = figures.find(key);
  return found != figures.end() && found->is_number() ? found->get<double>()
                                                       : std::numeric_limits<double>::quiet_NaN();
}
}  // namespace

double gameObjective(const nlohmann::json& figures, const TuneGameObjectiveWeights& w) {
  const double hit_rate = gameFigure(figures, "hit_rate");
  const double landing_m = gameFigure(figures, "median_landing_error_m");
  const double throws = gameFigure(figures, "throws");
  const double divergences = gameFigure(figures, "divergences");
  const double divergence_rate = throws > 0.0 && std::isfinite(divergences) ? divergences / throws : 0.0;
  return (1.0 - (std::isfinite(hit_rate) ? hit_rate : 0.0)) / w.miss_rate_scale +
         (std::isfinite(landing_m) ? landing_m : w.no_landing_error_m) / w.landing_scale_m +
         w.divergence_penalty * divergence_rate;
}

}  // namespace doggy::experiments
