#include "sweep_config.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <set>

#include <fmt/format.h>

#include "bench_run.hpp"
#include "doggy/ball/ball_parameters.hpp"
#include "doggy/robot/yaml_schema.hpp"
#include "plant_variant.hpp"

namespace doggy::experiments {
namespace {

using robot::yaml::Field;
using robot::yaml::Keys;

constexpr robot::yaml::FileKind kFileKind{"sweep config file", "YAML document"};
// Bounds that keep a typo from starting a sweep of years, not limits of the method.
constexpr int kMaxPoints = 1000000;
constexpr std::size_t kMaxEvaluations = 10000000;
constexpr int kMaxRepeats = 100;
constexpr int kMaxIterations = 10000;
constexpr int kMaxGameThrows = 100000;
constexpr double kMaxSeed = 9007199254740992.0;  // 2^53: every integer exact

enum class Kind { kReal, kInteger, kShape };

/// One sweepable setting: how its values read and where they go.
struct ParameterInfo {
  std::string name;
  Kind kind;
  std::function<void(SweepPoint&, const nlohmann::json&)> apply;
  std::function<double(const problems::BattingConfig&)> read = nullptr;  ///< real-valued ones only
};

problems::BarrierShape shapeOf(const nlohmann::json& value) {
  return value.get<std::string>() == "cosh" ? problems::BarrierShape::kCosh : problems::BarrierShape::kPower;
}

template <typename Accessor>
ParameterInfo real(std::string name, Accessor field) {
  return {std::move(name), Kind::kReal,
          [field](SweepPoint& p, const nlohmann::json& v) { field(p.config) = v.get<double>(); },
          [field](const problems::BattingConfig& c) {
            problems::BattingConfig copy = c;  // the accessors give write access; reads are rare
            return field(copy);
          }};
}

const std::vector<ParameterInfo>& parameterTable() {
  using problems::BattingConfig;
  static const std::vector<ParameterInfo> table = {
      real("w_p", [](BattingConfig& c) -> double& { return c.weights.hit_position_per_m2; }),
      real("w_v", [](BattingConfig& c) -> double& { return c.weights.hit_velocity_s2_per_m2; }),
      real("w_pr", [](BattingConfig& c) -> double& { return c.weights.return_position_per_rad2; }),
      real("w_vr", [](BattingConfig& c) -> double& { return c.weights.return_velocity_s2_per_rad2; }),
      real("t_m", [](BattingConfig& c) -> double& { return c.weights.return_margin_s; }),
      real("terminal_scale", [](BattingConfig& c) -> double& { return c.weights.terminal_scale; }),
      real("w_u", [](BattingConfig& c) -> double& { return c.weights.torque_per_Nm2; }),
      real("w_vib", [](BattingConfig& c) -> double& { return c.weights.vibration_s2_per_rad2; }),
      real("joint_barrier_weight", [](BattingConfig& c) -> double& { return c.weights.joint_barrier_weight; }),
      {"joint_barrier_shape", Kind::kShape,
       [](SweepPoint& p, const nlohmann::json& v) { p.config.weights.joint_barrier.shape = shapeOf(v); }},
      real("gamma_x", [](BattingConfig& c) -> double& { return c.weights.joint_barrier.steepness; }),
      real("alpha", [](BattingConfig& c) -> double& { return c.weights.torque_barrier_weight; }),
      {"torque_barrier_shape", Kind::kShape,
       [](SweepPoint& p, const nlohmann::json& v) { p.config.weights.torque_barrier.shape = shapeOf(v); }},
      real("gamma_u", [](BattingConfig& c) -> double& { return c.weights.torque_barrier.steepness; }),
      real("delta", [](BattingConfig& c) -> double& { return c.weights.command_damping_per_Nm2; }),
      real("horizon_s", [](BattingConfig& c) -> double& { return c.horizon_s; }),
      {"substeps", Kind::kInteger, [](SweepPoint& p, const nlohmann::json& v) { p.config.model_substeps = v.get<int>(); }},
      {"iterations", Kind::kInteger,
       [](SweepPoint& p, const nlohmann::json& v) { p.overrides.iterations = v.get<int>(); }},
  };
  return table;
}

const ParameterInfo& infoOf(const std::string& name) {
  const std::vector<ParameterInfo>& table = parameterTable();
  return *std::find_if(table.begin(), table.end(), [&name](const ParameterInfo& p) { return p.name == name; });
}

std::string joined(const std::vector<std::string>& names) {
  std::string text;
  for (const std::string& name : names) text += (text.empty() ? "" : ", ") + name;
  return text;
}

/// A whole number an int holds (1e12 substeps is refused here, before it is rounded to an int).
bool isInteger(double number) {
  return std::floor(number) == number && std::abs(number) <= static_cast<double>(std::numeric_limits<int>::max());
}

/// `value` as the point resolves it: the horizon on whole samples, integers as integers.
nlohmann::json resolvedValue(const ParameterInfo& info, double number, double sample_time_s) {
  if (info.kind == Kind::kInteger) return static_cast<int>(std::lround(number));
  if (info.name == "horizon_s") return static_cast<double>(std::lround(number / sample_time_s)) * sample_time_s;
  return number;
}

/// Applies `value` of `info` to a copy of the base and checks the result as the batting config
/// loader checks a file (one validator for both), and the iteration count's range.
void checkValue(const Field& where, const ParameterInfo& info, const nlohmann::json& value,
                const problems::BattingConfig& base) {
  if (info.name == "iterations") {
    const int count = value.get<int>();
    if (count < 1 || count > kMaxIterations) where.fail(fmt::format("iterations {} is not in [1, {}]", count, kMaxIterations));
    return;
  }
  if (info.name == "horizon_s" && value.get<double>() <= 0.0) where.fail("horizon_s rounds to no sample");
  SweepPoint point;
  point.config = base;
  info.apply(point, value);
  try {
    (void)problems::parseBattingConfig(problems::formatBattingConfig(point.config), "the batting config");
  } catch (const problems::ConfigError& error) {
    where.fail(fmt::format("{} = {} makes an invalid batting config: {}", info.name, value.dump(), error.what()));
  }
}

SweptParameter readParameter(const Field& field, SweepDesign design, const problems::BattingConfig& base,
                             double sample_time_s, std::set<std::string>& seen) {
  return field.mapping([&](Keys& keys) {
    SweptParameter parameter;
    const Field name_field = keys["name"];
    parameter.name = name_field.text();
    const std::vector<std::string>& names = sweptParameterNames();
    if (std::find(names.begin(), names.end(), parameter.name) == names.end()) {
      name_field.fail(fmt::format("unknown parameter '{}' (known: {})", parameter.name, joined(names)));
    }
    if (!seen.insert(parameter.name).second) name_field.fail(fmt::format("'{}' is swept twice", parameter.name));
    const ParameterInfo& info = infoOf(parameter.name);
    const std::optional<Field> values = keys.optional("values");
    const std::optional<Field> range = keys.optional("range");
    const std::optional<Field> scale = keys.optional("scale");
    if (values.has_value() == range.has_value()) field.fail("give either values or range");
    if (values) {
      if (scale) scale->fail("scale belongs to a range");
      for (const Field& element : values->elements("a list of values")) {
        nlohmann::json value;
        if (info.kind == Kind::kShape) {
          const std::string text = element.text();
          if (text != "power" && text != "cosh") element.fail(fmt::format("expected power or cosh, got '{}'", text));
          value = text;
        } else {
          const double number = element.number();
          if (info.kind == Kind::kInteger && !isInteger(number)) element.fail("expected an integer");
          value = resolvedValue(info, number, sample_time_s);
        }
        checkValue(element, info, value, base);
        if (std::find(parameter.values.begin(), parameter.values.end(), value) != parameter.values.end()) {
          element.fail(fmt::format("the value {} is listed twice", value.dump()));
        }
        parameter.values.push_back(std::move(value));
      }
      if (parameter.values.empty()) values->fail("expected at least one value");
    } else {
      if (design == SweepDesign::kGrid) range->fail("a grid takes values; a range is for random and latin-hypercube");
      if (info.kind == Kind::kShape) range->fail(fmt::format("{} takes values (power, cosh), not a range", parameter.name));
      const std::vector<Field> ends = range->elements("a range [low, high]");
      if (ends.size() != 2) range->fail(fmt::format("expected [low, high], got {} numbers", ends.size()));
      const std::array<double, 2> bounds = {ends[0].number(), ends[1].number()};
      if (!(bounds[0] <= bounds[1])) range->fail("low must not exceed high");
      for (std::size_t i = 0; i < 2; ++i) {
        if (info.kind == Kind::kInteger && !isInteger(bounds[i])) ends[i].fail("expected an integer");
        checkValue(ends[i], info, resolvedValue(info, bounds[i], sample_time_s), base);
      }
      parameter.range = bounds;
      if (scale) {
        const std::string text = scale->text();
        if (text != "linear" && text != "log") scale->fail(fmt::format("expected linear or log, got '{}'", text));
        parameter.log_scale = text == "log";
        if (parameter.log_scale && !(bounds[0] > 0.0)) range->fail("a log scale needs a positive low end");
      }
    }
    return parameter;
  });
}

std::vector<std::string> readNames(const Field& field, const std::vector<std::string>& known, const char* what) {
  std::vector<std::string> names;
  for (const Field& element : field.elements(what)) {
    std::string name = element.text();
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      element.fail(fmt::format("unknown name '{}' (known: {})", name, joined(known)));
    }
    if (std::find(names.begin(), names.end(), name) != names.end()) element.fail(fmt::format("'{}' is listed twice", name));
    names.push_back(std::move(name));
  }
  if (names.empty()) field.fail("expected at least one name");
  return names;
}

std::uint64_t readSeed(const Field& field) {
  const double seed = field.number(0.0, kMaxSeed);
  if (std::floor(seed) != seed) field.fail("expected a non-negative integer");
  return static_cast<std::uint64_t>(seed);
}

/// The `game` section; `tuning`: a tune file's, which also takes `held_out_seed`.
SweepGame readGame(const Field& field, const std::filesystem::path& base_folder, bool tuning) {
  return field.mapping([&](Keys& keys) {
    SweepGame game;
    const Field throws = keys["throws"];
    const double count = throws.number(1.0, kMaxGameThrows);
    if (std::floor(count) != count) throws.fail("expected an integer");
    game.throws = static_cast<int>(count);
    game.seed = readSeed(keys["seed"]);
    if (const std::optional<Field> scene = keys.optional("scene")) {
      game.scene = scene->text();
      if (game.scene != "plain" && game.scene != "clutter") {
        scene->fail(fmt::format("expected plain or clutter, got '{}'", game.scene));
      }
    }
    const std::optional<Field> ball = keys.optional("ball");
    game.ball_file = ball ? base_folder / ball->text() : ball::defaultBallFile();
    try {
      (void)ball::loadBallParameters(game.ball_file);
      game.ball_file_hash = stableHash(robot::yaml::readFile(game.ball_file, {"ball file", "YAML document"}));
    } catch (const std::exception& error) {
      if (ball) ball->fail(error.what());
      throw SweepConfigError(error.what());
    }
    if (tuning) {
      const Field held_out = keys["held_out_seed"];
      game.held_out_seed = readSeed(held_out);
      if (*game.held_out_seed == game.seed) held_out.fail("must differ from seed (the held-out throws are others)");
    }
    return game;
  });
}

std::vector<SweepTaskSet> readTaskSets(const Field& tasks, const std::filesystem::path& base_folder,
                                       const robot::RobotParameters& robot_parameters,
                                       const problems::BattingConfig& base) {
  std::vector<SweepTaskSet> sets;
  for (const Field& element : tasks.elements("a list of task-set files")) {
    SweepTaskSet set;
    set.name = element.text();
    set.file = set.name == "default" ? defaultTaskSetFile() : base_folder / set.name;
    for (const SweepTaskSet& other : sets) {
      if (other.name == set.name) element.fail(fmt::format("'{}' is listed twice", set.name));
    }
    try {
      set.tasks = problems::loadTaskSet(set.file, robot_parameters, base);
    } catch (const problems::TaskSetError& error) {
      element.fail(error.what());
    }
    sets.push_back(std::move(set));
  }
  if (sets.empty()) tasks.fail("expected at least one task set");
  return sets;
}

/// `evaluation` (bench by default) and what it needs: bench's tasks, mode and repeats, or the
/// game section (whose throws take the place of the tasks, always in the MPC).
void readEvaluation(Keys& keys, SweepConfig& config, const std::filesystem::path& base_folder,
                    const robot::RobotParameters& robot_parameters, bool tuning) {
  if (const std::optional<Field> kind = keys.optional("evaluation")) {
    const std::string text = kind->text();
    if (text != "bench" && text != "game") kind->fail(fmt::format("expected bench or game, got '{}'", text));
    config.evaluation = text == "game" ? EvaluationKind::kGame : EvaluationKind::kBench;
  }
  if (config.evaluation == EvaluationKind::kGame) {
    for (const char* bench_only : {"tasks", "mode", "repeats"}) {
      if (const std::optional<Field> field = keys.optional(bench_only)) {
        field->fail("not with evaluation: game (the game's throws are its tasks, played by the MPC)");
      }
    }
    config.game = readGame(keys["game"], base_folder, tuning);
    config.mode = ClosedLoopMode::kMpc;
    return;
  }
  if (const std::optional<Field> game = keys.optional("game")) game->fail("only with evaluation: game");
  config.task_sets = readTaskSets(keys["tasks"], base_folder, robot_parameters, config.base_config);
  if (const std::optional<Field> mode = keys.optional("mode")) {
    const std::string text = mode->text();
    if (text != "open-loop" && text != "mpc") mode->fail(fmt::format("expected open-loop or mpc, got '{}'", text));
    config.mode = text == "mpc" ? ClosedLoopMode::kMpc : ClosedLoopMode::kOpenLoop;
  }
  if (const std::optional<Field> repeats = keys.optional("repeats")) {
    const double count = repeats->number(1.0, kMaxRepeats);
    if (std::floor(count) != count) repeats->fail("expected an integer");
    config.repeats = static_cast<int>(count);
  }
}

/// `read_extra` null: a sweep config (with `design`). Otherwise the tune file's form: no
/// `design` (the parameters are read as a random design's, so they may take ranges), and
/// `read_extra` reads its own keys from the same mapping.
SweepConfig readSweepConfig(const Field& root, const std::filesystem::path& base_folder,
                            const robot::RobotParameters& robot_parameters, const ExtraConfigKeys* read_extra) {
  return root.mapping([&](Keys& keys) {
    SweepConfig config;
    if (read_extra != nullptr) {
      config.design = SweepDesign::kRandom;
      (*read_extra)(keys, base_folder);
    } else keys["design"].mapping([&config](Keys& design) {
      const Field type = design["type"];
      const std::string name = type.text();
      if (name == "grid") {
        config.design = SweepDesign::kGrid;
      } else if (name == "random") {
        config.design = SweepDesign::kRandom;
      } else if (name == "latin-hypercube") {
        config.design = SweepDesign::kLatinHypercube;
      } else {
        type.fail(fmt::format("expected grid, random or latin-hypercube, got '{}'", name));
      }
      if (config.design != SweepDesign::kGrid) {
        const Field n = design["n"];
        const double points = n.number(1.0, kMaxPoints);
        if (std::floor(points) != points) n.fail("expected an integer");
        config.points = static_cast<int>(points);
        config.seed = readSeed(design["seed"]);
      }
      return 0;
    });
    if (const std::optional<Field> file = keys.optional("batting_config")) {
      config.batting_config_file = base_folder / file->text();
    } else {
      config.batting_config_file = problems::defaultBattingConfigFile();
    }
    try {
      config.base_config = problems::loadBattingConfig(config.batting_config_file);
    } catch (const problems::ConfigError& error) {
      throw SweepConfigError(error.what());
    }
    std::set<std::string> seen;
    for (const Field& element : keys["parameters"].elements("a list of parameters")) {
      config.parameters.push_back(readParameter(element, config.design, config.base_config,
                                                robot_parameters.sample_time_s, seen));
    }
    readEvaluation(keys, config, base_folder, robot_parameters, read_extra != nullptr);
    config.plants = readNames(keys["plants"], plantVariantNames(), "a list of plant variants");
    config.solvers = readNames(keys["solvers"], solvers::registeredSolverNames(), "a list of solvers");
    return config;
  });
}

// --- points -----------------------------------------------------------------------------------

/// Uniform in [0, 1) from the top 53 bits: the same on every platform, unlike
/// std::uniform_real_distribution.
double uniform(std::mt19937_64& generator) { return static_cast<double>(generator() >> 11) * 0x1.0p-53; }

/// Index in [0, count) from the top bits (count ≤ 2^32, so the bias is below 2^-32).
std::size_t uniformIndex(std::mt19937_64& generator, std::size_t count) {
  return static_cast<std::size_t>((generator() >> 32) * count >> 32);
}

/// The value of `parameter` at the unit coordinate u ∈ [0, 1).
nlohmann::json valueAt(const SweptParameter& parameter, double u, double sample_time_s) {
  const ParameterInfo& info = infoOf(parameter.name);
  if (!parameter.values.empty()) {
    const std::size_t count = parameter.values.size();
    return parameter.values[std::min(count - 1, static_cast<std::size_t>(u * static_cast<double>(count)))];
  }
  const auto [low, high] = *parameter.range;
  if (info.kind == Kind::kInteger) {
    const double span = high - low + 1.0;
    return static_cast<int>(low + std::min(span - 1.0, std::floor(u * span)));
  }
  const double value =
      parameter.log_scale ? std::exp(std::log(low) + u * (std::log(high) - std::log(low))) : low + u * (high - low);
  return resolvedValue(info, std::clamp(value, low, high), sample_time_s);
}

SweepPoint makePoint(const SweepConfig& config, const std::vector<nlohmann::json>& values) {
  SweepPoint point;
  point.config = config.base_config;
  for (std::size_t p = 0; p < config.parameters.size(); ++p) {
    infoOf(config.parameters[p].name).apply(point, values[p]);
    point.values[config.parameters[p].name] = values[p];
  }
  return point;
}

nlohmann::json battingConfigJson(const problems::BattingConfig& c) {
  const auto barrier = [](double weight, const problems::Barrier& b) {
    return nlohmann::json{{"weight", weight},
                          {"shape", b.shape == problems::BarrierShape::kCosh ? "cosh" : "power"},
                          {"steepness", b.steepness}};
  };
  const problems::BattingWeights& w = c.weights;
  return {{"horizon_s", c.horizon_s},
          {"model", {{"substeps", c.model_substeps}, {"input_hold", c.input_hold == robot::InputHold::kPwm ? "pwm" : "torque"}}},
          {"task_tolerances",
           {{"sphere_distance_m", c.task_tolerances.sphere_distance_m},
            {"radial_velocity_mps", c.task_tolerances.radial_velocity_mps}}},
          {"weights",
           {{"hit_position_per_m2", w.hit_position_per_m2},
            {"hit_velocity_s2_per_m2", w.hit_velocity_s2_per_m2},
            {"return_position_per_rad2", w.return_position_per_rad2},
            {"return_velocity_s2_per_rad2", w.return_velocity_s2_per_rad2},
            {"return_margin_s", w.return_margin_s},
            {"terminal_scale", w.terminal_scale},
            {"torque_per_Nm2", w.torque_per_Nm2},
            {"vibration_s2_per_rad2", w.vibration_s2_per_rad2},
            {"joint_barrier", barrier(w.joint_barrier_weight, w.joint_barrier)},
            {"torque_barrier", barrier(w.torque_barrier_weight, w.torque_barrier)},
            {"command_damping_per_Nm2", w.command_damping_per_Nm2}}}};
}

nlohmann::json taskJson(const SweepTaskSet& set, const problems::TaskSetEntry& entry) {
  const auto vector = [](const auto& v) {
    std::vector<double> values(v.data(), v.data() + v.size());
    return values;
  };
  return {{"set", set.name},
          {"id", entry.id},
          {"t_d_s", entry.task.hit_time_s},
          {"p_d_m", vector(entry.task.position_m)},
          {"v_d_mps", vector(entry.task.velocity_mps)},
          {"initial_state", entry.initial_state ? nlohmann::json(vector(*entry.initial_state)) : nlohmann::json(nullptr)}};
}

}  // namespace

const char* toString(EvaluationKind kind) { return kind == EvaluationKind::kGame ? "game" : "bench"; }

const char* toString(SweepDesign design) {
  switch (design) {
    case SweepDesign::kGrid: return "grid";
    case SweepDesign::kRandom: return "random";
    case SweepDesign::kLatinHypercube: return "latin-hypercube";
  }
  return "invalid";
}

const std::vector<std::string>& sweptParameterNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> list;
    for (const ParameterInfo& info : parameterTable()) list.push_back(info.name);
    return list;
  }();
  return names;
}

SweepConfig parseSweepConfig(const std::string& yaml_text, const std::string& source_name,
                             const std::filesystem::path& base_folder, const robot::RobotParameters& parameters) {
  SweepConfig config = robot::yaml::rethrowAs<SweepConfigError>([&] {
    return robot::yaml::readDocument(yaml_text, source_name, kFileKind, [&](const Field& root) {
      return readSweepConfig(root, base_folder, parameters, nullptr);
    });
  });
  config.file = source_name;
  return config;
}

SweepConfig loadSweepConfig(const std::filesystem::path& file, const robot::RobotParameters& parameters) {
  const std::string text =
      robot::yaml::rethrowAs<SweepConfigError>([&file] { return robot::yaml::readFile(file, kFileKind); });
  return parseSweepConfig(text, file.string(), file.parent_path(), parameters);
}

SweepConfig parseSweepConfigWithoutDesign(const std::string& yaml_text, const std::string& source_name,
                                          const std::filesystem::path& base_folder,
                                          const robot::RobotParameters& parameters, const ExtraConfigKeys& read_extra,
                                          const robot::yaml::FileKind& kind) {
  SweepConfig config = robot::yaml::rethrowAs<SweepConfigError>([&] {
    return robot::yaml::readDocument(yaml_text, source_name, kind, [&](const Field& root) {
      return readSweepConfig(root, base_folder, parameters, &read_extra);
    });
  });
  config.file = source_name;
  return config;
}

bool isRealSweptParameter(const std::string& name) {
  const std::vector<std::string>& names = sweptParameterNames();
  return std::find(names.begin(), names.end(), name) != names.end() && infoOf(name).kind == Kind::kReal;
}

double sweptRealValue(const problems::BattingConfig& config, const std::string& name) {
  if (!isRealSweptParameter(name)) throw std::invalid_argument(fmt::format("'{}' is not a real-valued parameter", name));
  return infoOf(name).read(config);
}

nlohmann::json sweptValueAt(const SweptParameter& parameter, double u, double sample_time_s) {
  return valueAt(parameter, std::clamp(u, 0.0, 1.0), sample_time_s);
}

double unitCoordinateOf(const SweptParameter& parameter, double value) {
  const auto [low, high] = *parameter.range;
  if (!(high > low)) return 0.0;
  const double u = parameter.log_scale ? (std::log(value) - std::log(low)) / (std::log(high) - std::log(low))
                                       : (value - low) / (high - low);
  return std::clamp(u, 0.0, 1.0);
}

SweepPoint sweepPointOf(const SweepConfig& config, const std::vector<nlohmann::json>& values) {
  return makePoint(config, values);
}

std::vector<SweepPoint> designPoints(const SweepConfig& config, const robot::RobotParameters& parameters) {
  const std::size_t dimensions = config.parameters.size();
  const double sample_time_s = parameters.sample_time_s;
  std::vector<SweepPoint> points;
  if (config.design == SweepDesign::kGrid) {
    std::size_t count = 1;
    for (const SweptParameter& parameter : config.parameters) {
      count *= parameter.values.size();
      if (count > static_cast<std::size_t>(kMaxPoints)) {
        throw SweepConfigError(fmt::format("{}: parameters: the grid has more than {} points", config.file.string(), kMaxPoints));
      }
    }
    std::vector<nlohmann::json> values(dimensions);
    for (std::size_t i = 0; i < count; ++i) {
      // The last parameter varies fastest.
      std::size_t rest = i;
      for (std::size_t p = dimensions; p-- > 0;) {
        const std::vector<nlohmann::json>& list = config.parameters[p].values;
        values[p] = list[rest % list.size()];
        rest /= list.size();
      }
      points.push_back(makePoint(config, values));
    }
    return points;
  }
  std::mt19937_64 generator(config.seed);
  const auto n = static_cast<std::size_t>(config.points);
  std::vector<std::vector<double>> unit(n, std::vector<double>(dimensions));
  if (config.design == SweepDesign::kRandom) {
    for (std::size_t i = 0; i < n; ++i) {
      for (std::size_t p = 0; p < dimensions; ++p) unit[i][p] = uniform(generator);
    }
  } else {
    for (std::size_t p = 0; p < dimensions; ++p) {
      std::vector<std::size_t> strata(n);
      for (std::size_t i = 0; i < n; ++i) strata[i] = i;
      for (std::size_t i = n; i-- > 1;) std::swap(strata[i], strata[uniformIndex(generator, i + 1)]);  // Fisher–Yates
      for (std::size_t i = 0; i < n; ++i) {
        unit[i][p] = (static_cast<double>(strata[i]) + uniform(generator)) / static_cast<double>(n);
      }
    }
  }
  std::vector<nlohmann::json> values(dimensions);
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t p = 0; p < dimensions; ++p) values[p] = valueAt(config.parameters[p], unit[i][p], sample_time_s);
    points.push_back(makePoint(config, values));
  }
  return points;
}

ClosedLoopSettings evaluationSettings(const SweepConfig& config, const SweepPoint& point,
                                      const SweepEvaluation& evaluation) {
  ClosedLoopSettings settings;
  settings.solver = config.solvers[evaluation.solver];
  settings.solver_overrides = point.overrides;
  settings.mode = config.mode;
  settings.plant = plantVariantOptions(config.plants[evaluation.plant], 1);
  if (config.evaluation == EvaluationKind::kGame) return settings;  // the game sets each throw's duration
  // Open loop, the run covers the horizon the policy was computed for (as doggy bench).
  if (config.mode == ClosedLoopMode::kOpenLoop) settings.duration_s = point.config.horizon_s;
  return settings;
}

namespace {

nlohmann::json gameJson(const SweepGame& game) {
  return {{"throws", game.throws}, {"seed", game.seed}, {"scene", game.scene}, {"perception", "model"},
          {"ball_file_hash", game.ball_file_hash}};
}

/// Adds `e` unless its settings are already in the list (then they are one evaluation).
void addEvaluation(const SweepConfig& config, SweepEvaluation e, const nlohmann::json& settings_json,
                   std::set<std::string>& keys, std::vector<SweepEvaluation>& evaluations) {
  e.settings_json = settings_json.dump();
  e.key = stableHash(e.settings_json);
  if (!keys.insert(e.key).second) return;
  e.index = evaluations.size();
  evaluations.push_back(std::move(e));
  if (evaluations.size() > kMaxEvaluations) {
    throw SweepConfigError(fmt::format("{}: more than {} evaluations", config.file.string(), kMaxEvaluations));
  }
}

nlohmann::json iterationsJson(const SweepPoint& point) {
  return point.overrides.iterations ? nlohmann::json(*point.overrides.iterations) : nlohmann::json(nullptr);
}

/// A game sweep's list: points × plants × solvers, each a game of the same throws.
std::vector<SweepEvaluation> gameEvaluations(const SweepConfig& config, const std::vector<SweepPoint>& points) {
  std::vector<SweepEvaluation> evaluations;
  std::set<std::string> keys;
  const nlohmann::json game = gameJson(config.game);
  for (std::size_t p = 0; p < points.size(); ++p) {
    const nlohmann::json batting = battingConfigJson(points[p].config);
    for (std::size_t plant = 0; plant < config.plants.size(); ++plant) {
      for (std::size_t solver = 0; solver < config.solvers.size(); ++solver) {
        SweepEvaluation e;
        e.point = p;
        e.plant = plant;
        e.solver = solver;
        const nlohmann::json settings_json = {{"batting_config", batting},
                                              {"parameters", points[p].values},
                                              {"game", game},
                                              {"plant", config.plants[plant]},
                                              {"solver", config.solvers[solver]},
                                              {"iterations", iterationsJson(points[p])},
                                              {"mode", toString(ClosedLoopMode::kMpc)},
                                              {"firmware", "ideal"}};
        addEvaluation(config, e, settings_json, keys, evaluations);
      }
    }
  }
  return evaluations;
}

}  // namespace

std::vector<SweepEvaluation> sweepEvaluations(const SweepConfig& config, const std::vector<SweepPoint>& points,
                                              const robot::RobotParameters& parameters) {
  if (config.evaluation == EvaluationKind::kGame) return gameEvaluations(config, points);
  std::vector<SweepEvaluation> evaluations;
  std::set<std::string> keys;
  for (std::size_t p = 0; p < points.size(); ++p) {
    const nlohmann::json batting = battingConfigJson(points[p].config);
    for (std::size_t s = 0; s < config.task_sets.size(); ++s) {
      const SweepTaskSet& set = config.task_sets[s];
      for (std::size_t t = 0; t < set.tasks.size(); ++t) {
        const nlohmann::json task = taskJson(set, set.tasks[t]);
        for (std::size_t plant = 0; plant < config.plants.size(); ++plant) {
          for (std::size_t solver = 0; solver < config.solvers.size(); ++solver) {
            SweepEvaluation e;
            e.point = p;
            e.task_set = s;
            e.task = t;
            e.plant = plant;
            e.solver = solver;
            ClosedLoopSettings settings = evaluationSettings(config, points[p], e);
            settings.initial_state = set.tasks[t].initial_state;
            try {
              validateClosedLoop(parameters, points[p].config, set.tasks[t].task, settings);
            } catch (const std::exception& error) {
              throw SweepConfigError(fmt::format("{}: point {} ({}), task '{}' of {}, solver {}: {}", config.file.string(),
                                                 p + 1, points[p].values.dump(), set.tasks[t].id, set.name,
                                                 settings.solver, error.what()));
            }
            const nlohmann::json settings_json = {
                {"batting_config", batting},
                {"parameters", points[p].values},
                {"task", task},
                {"plant", config.plants[plant]},
                {"solver", settings.solver},
                {"iterations", iterationsJson(points[p])},
                {"mode", toString(config.mode)},
                {"repeats", config.repeats},
                {"firmware", "ideal"}};
            addEvaluation(config, e, settings_json, keys, evaluations);
          }
        }
      }
    }
  }
  return evaluations;
}

std::string sweepDescription(const SweepConfig& config, const robot::RobotParameters& parameters) {
  nlohmann::json described_parameters = nlohmann::json::array();
  for (const SweptParameter& p : config.parameters) {
    nlohmann::json j = {{"name", p.name}};
    if (p.range) {
      j["range"] = {(*p.range)[0], (*p.range)[1]};
      j["scale"] = p.log_scale ? "log" : "linear";
    } else {
      j["values"] = p.values;
    }
    described_parameters.push_back(std::move(j));
  }
  nlohmann::json task_sets = nlohmann::json::array();
  for (const SweepTaskSet& set : config.task_sets) {
    nlohmann::json tasks = nlohmann::json::array();
    for (const problems::TaskSetEntry& entry : set.tasks) tasks.push_back(taskJson(set, entry));
    task_sets.push_back({{"name", set.name}, {"tasks", std::move(tasks)}});
  }
  nlohmann::json description = {
      {"design", {{"type", toString(config.design)}, {"n", config.points}, {"seed", config.seed}}},
      {"parameters", std::move(described_parameters)},
      {"task_sets", std::move(task_sets)},
      {"plants", config.plants},
      {"solvers", config.solvers},
      {"mode", toString(config.mode)},
      {"repeats", config.repeats},
      {"base_batting_config", battingConfigJson(config.base_config)},
      {"robot_parameters_hash", stableHash(robot::formatParameters(parameters))}};
  // A bench sweep's description is what it was before games came (its databases stay valid).
  if (config.evaluation == EvaluationKind::kGame) {
    description["evaluation"] = toString(config.evaluation);
    description["game"] = gameJson(config.game);
  }
  return description.dump();
}

std::string stableHash(std::string_view text) {
  std::uint64_t hash = 14695981039346656037ULL;
  for (const char c : text) {
    hash ^= static_cast<std::uint8_t>(c);
    hash *= 1099511628211ULL;
  }
  return fmt::format("{:016x}", hash);
}

}  // namespace doggy::experiments
