// The batting problem of thesis §5.4 (Fig. 5.2) and its config file, problems/batting.yaml.
//
// The schedule of the stage costs, per step n = 0..N−1 (N = T / T_s):
//   - hit position and hit velocity at the hit step n_d only (§5.4.1 "Wait and Hit");
//   - return to the initial position at every step when waiting, and from n_d + t_m / T_s on when
//     hitting, so the hit and the return never pull against each other (§5.4.1);
//   - torque, vibration, joint barrier and torque barrier at every step (§5.4.1, §5.4.2);
//   - command damping at every step when δ > 0 (§5.4.2 "Damping").
// The terminal cost at n = N is the return cost, scaled (§5.4.3).
//
// Reading the config: every value goes through a `Field` that knows its file and key path, and
// maps are read through `Keys`, which rejects keys nobody asked for (a misspelt key must fail
// loudly rather than leave its weight at zero). The same scheme as robot/src/parameters.cpp.

#include "doggy/problems/batting_problem.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <exception>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>

#include <fmt/format.h>
#include <yaml-cpp/yaml.h>

#ifndef DOGGY_DEFAULT_BATTING_CONFIG_FILE
#error "DOGGY_DEFAULT_BATTING_CONFIG_FILE must name problems/batting.yaml (problems/CMakeLists.txt sets it)"
#endif

namespace doggy::problems {

// =================================================================================================
// The config file
// =================================================================================================
namespace {

// Sanity bounds that catch unit mistakes (ms for s) and values no barrier can use, not physics.
constexpr double kMaxHorizon_s = 10.0;
constexpr double kMinSteepness = 1.0;    // below 1 the barrier is not C² at z = 0 (power shape)
constexpr double kMaxSteepness = 100.0;  // cosh(γ) overflows past about 710; 100 is already a wall

constexpr std::array<std::pair<robot::InputHold, std::string_view>, 2> kInputHoldNames{{
    {robot::InputHold::kTorque, "torque"},
    {robot::InputHold::kPwm, "pwm"},
}};
constexpr std::array<std::pair<BarrierShape, std::string_view>, 2> kShapeNames{{
    {BarrierShape::kPower, "power"},
    {BarrierShape::kCosh, "cosh"},
}};

/// The message must stay one line even if a key or value holds a line break.
std::string oneLine(std::string_view text) {
  std::string result;
  result.reserve(text.size());
  for (const char character : text) {
    if (character == '\n') {
      result += "\\n";
    } else if (character == '\r') {
      result += "\\r";
    } else {
      result += character;
    }
  }
  return result;
}

/// Throws "<file>: <location>: <problem>"; problems of the whole file have no location.
[[noreturn]] void throwError(std::string_view source_name, std::string_view location,
                             std::string_view problem) {
  if (location.empty()) throw ConfigError(oneLine(fmt::format("{}: {}", source_name, problem)));
  throw ConfigError(oneLine(fmt::format("{}: {}: {}", source_name, location, problem)));
}

std::string describeNode(const YAML::Node& node) {
  if (!node.IsDefined()) return "nothing";
  switch (node.Type()) {
    case YAML::NodeType::Scalar:
      return fmt::format("'{}'", node.Scalar());
    case YAML::NodeType::Sequence:
      return "a sequence";
    case YAML::NodeType::Map:
      return "a mapping";
    case YAML::NodeType::Null:
    case YAML::NodeType::Undefined:
      break;
  }
  return "an empty value";
}

// A quoted scalar is a string in YAML even when it looks like a number.
bool isQuoted(const YAML::Node& node) {
  return node.Tag() == "!" || node.Tag() == "tag:yaml.org,2002:str";
}

/// YAML allows a leading '+', std::from_chars does not.
std::string_view withoutPlusSign(std::string_view text) {
  if (text.size() > 1 && text.front() == '+' && text[1] != '-' && text[1] != '+') text.remove_prefix(1);
  return text;
}

/// The YAML spellings of infinity and not-a-number (std::from_chars knows only "inf", "nan").
bool parseYamlSpecialNumber(std::string_view text, double& value) {
  constexpr std::array<std::string_view, 6> kInfinity{".inf", ".Inf", ".INF", "+.inf", "+.Inf", "+.INF"};
  constexpr std::array<std::string_view, 3> kNegativeInfinity{"-.inf", "-.Inf", "-.INF"};
  constexpr std::array<std::string_view, 3> kNotANumber{".nan", ".NaN", ".NAN"};
  const auto isOneOf = [text](const auto& spellings) {
    return std::find(spellings.begin(), spellings.end(), text) != spellings.end();
  };
  if (isOneOf(kInfinity)) {
    value = std::numeric_limits<double>::infinity();
  } else if (isOneOf(kNegativeInfinity)) {
    value = -std::numeric_limits<double>::infinity();
  } else if (isOneOf(kNotANumber)) {
    value = std::numeric_limits<double>::quiet_NaN();
  } else {
    return false;
  }
  return true;
}

/// One node of the config and where it is: the source name and its key path.
class Field {
 public:
  Field(YAML::Node node, std::string_view source_name, std::string key_path)
      : node_(std::move(node)), source_name_(source_name), key_path_(std::move(key_path)) {}

  const YAML::Node& node() const { return node_; }
  std::string_view sourceName() const { return source_name_; }
  const std::string& keyPath() const { return key_path_; }

  [[noreturn]] void fail(std::string_view problem) const { throwError(source_name_, key_path_, problem); }

  /// A finite number in [lower, upper]; `lower_open` excludes the lower bound.
  double number(double lower, double upper = std::numeric_limits<double>::infinity(),
                bool lower_open = false) const {
    const double value = finiteNumber();
    const bool below = lower_open ? !(value > lower) : !(value >= lower);
    if (below || !(value <= upper)) {
      if (std::isinf(upper)) {
        fail(fmt::format("must be {} {}, got {}", lower_open ? "greater than" : "at least", lower, value));
      }
      fail(fmt::format("must be in {}{}, {}], got {}", lower_open ? "(" : "[", lower, upper, value));
    }
    return value;
  }

  int positiveInteger() const {
    const std::string_view text = numericText("an integer");
    long long value = 0;
    const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (error != std::errc{} || end != text.data() + text.size()) {
      fail(fmt::format("expected an integer, got {}", describeNode(node_)));
    }
    if (value < 1 || value > std::numeric_limits<int>::max()) {
      fail(fmt::format("must be an integer of at least 1, got {}", value));
    }
    return static_cast<int>(value);
  }

  /// One of the named choices, e.g. input_hold: torque | pwm.
  template <typename Enum, std::size_t Count>
  Enum choice(const std::array<std::pair<Enum, std::string_view>, Count>& names) const {
    if (!node_.IsScalar()) fail(fmt::format("expected a name, got {}", describeNode(node_)));
    const std::string& text = node_.Scalar();
    std::string list;
    for (const auto& [value, name] : names) {
      if (text == name) return value;
      list += (list.empty() ? "" : ", ") + std::string(name);
    }
    fail(fmt::format("must be one of {}, got '{}'", list, text));
  }

  template <typename ReadKeys>
  auto mapping(ReadKeys&& read_keys) const;

 private:
  std::string_view numericText(std::string_view what) const {
    if (!node_.IsScalar()) fail(fmt::format("expected {}, got {}", what, describeNode(node_)));
    if (isQuoted(node_)) fail(fmt::format("expected {}, got the string \"{}\"", what, node_.Scalar()));
    return withoutPlusSign(node_.Scalar());
  }

  double finiteNumber() const {
    const std::string_view text = numericText("a number");
    double value = 0.0;
    if (!parseYamlSpecialNumber(text, value)) {
      const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
      if (error == std::errc::result_out_of_range) fail(fmt::format("must be finite, got {}", node_.Scalar()));
      if (error != std::errc{} || end != text.data() + text.size()) {
        fail(fmt::format("expected a number, got {}", describeNode(node_)));
      }
    }
    if (!std::isfinite(value)) fail(fmt::format("must be finite, got {}", node_.Scalar()));
    return value;
  }

  YAML::Node node_;
  std::string_view source_name_;
  std::string key_path_;
};

/// The keys of one mapping: every key read is required; rejectUnknown() then fails on keys that
/// were not read and on duplicates (which YAML parsers keep silently).
class Keys {
 public:
  explicit Keys(const Field& mapping) : mapping_(mapping) {
    if (!mapping_.node().IsMap()) {
      mapping_.fail(fmt::format("expected a mapping of keys, got {}", describeNode(mapping_.node())));
    }
  }

  Field operator[](const std::string& key) {
    YAML::Node value = mapping_.node()[key];
    Field field(value, mapping_.sourceName(), childPath(key));
    if (!value.IsDefined()) field.fail("missing key");
    read_keys_.push_back(key);
    return field;
  }

  void rejectUnknown() const {
    std::vector<std::string> seen_keys;
    for (const auto& entry : mapping_.node()) {
      if (!entry.first.IsScalar()) mapping_.fail("keys must be plain names");
      const std::string& key = entry.first.Scalar();
      if (std::find(seen_keys.begin(), seen_keys.end(), key) != seen_keys.end()) {
        throwError(mapping_.sourceName(), childPath(key), "duplicate key");
      }
      seen_keys.push_back(key);
      if (std::find(read_keys_.begin(), read_keys_.end(), key) == read_keys_.end()) {
        std::string known;
        for (const std::string& name : read_keys_) known += (known.empty() ? "" : ", ") + name;
        throwError(mapping_.sourceName(), childPath(key), fmt::format("unknown key (expected one of: {})", known));
      }
    }
  }

 private:
  std::string childPath(const std::string& key) const {
    return mapping_.keyPath().empty() ? key : fmt::format("{}.{}", mapping_.keyPath(), key);
  }

  const Field& mapping_;
  std::vector<std::string> read_keys_;
};

template <typename ReadKeys>
auto Field::mapping(ReadKeys&& read_keys) const {
  Keys keys(*this);
  auto result = std::forward<ReadKeys>(read_keys)(keys);
  keys.rejectUnknown();
  return result;
}

// --- the sections of batting.yaml, in file order -------------------------------------------------

constexpr double kInfinity = std::numeric_limits<double>::infinity();

Barrier readBarrier(Keys& keys) {
  Barrier barrier;
  barrier.shape = keys["shape"].choice(kShapeNames);
  barrier.steepness = keys["steepness"].number(kMinSteepness, kMaxSteepness);
  return barrier;
}

BattingWeights readWeights(const Field& field) {
  return field.mapping([](Keys& keys) {
    BattingWeights w;
    w.hit_position_per_m2 = keys["hit_position_per_m2"].number(0.0);
    w.hit_velocity_s2_per_m2 = keys["hit_velocity_s2_per_m2"].number(0.0);
    w.return_position_per_rad2 = keys["return_position_per_rad2"].number(0.0);
    w.return_velocity_s2_per_rad2 = keys["return_velocity_s2_per_rad2"].number(0.0);
    w.return_margin_s = keys["return_margin_s"].number(0.0, kMaxHorizon_s);
    w.terminal_scale = keys["terminal_scale"].number(0.0);
    w.torque_per_Nm2 = keys["torque_per_Nm2"].number(0.0);
    w.vibration_s2_per_rad2 = keys["vibration_s2_per_rad2"].number(0.0);
    keys["joint_barrier"].mapping([&w](Keys& barrier_keys) {
      w.joint_barrier_weight = barrier_keys["weight"].number(0.0);
      w.joint_barrier = readBarrier(barrier_keys);
      return 0;
    });
    keys["torque_barrier"].mapping([&w](Keys& barrier_keys) {
      w.torque_barrier_weight = barrier_keys["weight"].number(0.0);
      w.torque_barrier = readBarrier(barrier_keys);
      return 0;
    });
    w.command_damping_per_Nm2 = keys["command_damping_per_Nm2"].number(0.0);
    return w;
  });
}

BattingConfig readBattingConfig(const Field& root) {
  return root.mapping([](Keys& keys) {
    BattingConfig config;
    config.horizon_s = keys["horizon_s"].number(0.0, kMaxHorizon_s, /*lower_open=*/true);
    keys["model"].mapping([&config](Keys& model) {
      config.model_substeps = model["substeps"].positiveInteger();
      config.input_hold = model["input_hold"].choice(kInputHoldNames);
      return 0;
    });
    config.task_tolerances = keys["task_tolerances"].mapping([](Keys& tolerances) {
      TaskTolerances t;
      t.sphere_distance_m = tolerances["sphere_distance_m"].number(0.0, kInfinity, /*lower_open=*/true);
      t.radial_velocity_mps = tolerances["radial_velocity_mps"].number(0.0, kInfinity, /*lower_open=*/true);
      return t;
    });
    config.weights = readWeights(keys["weights"]);
    return config;
  });
}

// --- writing -------------------------------------------------------------------------------------

/// Shortest text that reads back to the same double; non-finite values get their YAML spelling,
/// so the written file stays valid YAML and reading it back names the bad key.
std::string formatNumber(double value) {
  if (std::isnan(value)) return ".nan";
  if (std::isinf(value)) return value > 0.0 ? ".inf" : "-.inf";
  return fmt::format("{}", value);
}

template <typename Enum, std::size_t Count>
std::string_view nameOf(Enum value, const std::array<std::pair<Enum, std::string_view>, Count>& names) {
  for (const auto& [known, name] : names) {
    if (known == value) return name;
  }
  return "invalid";  // not readable back, so a corrupted value cannot pass silently
}

void appendBarrier(std::string& out, std::string_view key, double weight, const Barrier& barrier) {
  fmt::format_to(std::back_inserter(out),
                 "  {}:\n"
                 "    weight: {}\n"
                 "    shape: {}\n"
                 "    steepness: {}\n",
                 key, formatNumber(weight), nameOf(barrier.shape, kShapeNames), formatNumber(barrier.steepness));
}

}  // namespace

std::filesystem::path defaultBattingConfigFile() { return DOGGY_DEFAULT_BATTING_CONFIG_FILE; }

BattingConfig loadBattingConfig(const std::filesystem::path& file) {
  const std::string source_name = file.string();
  std::string text;
  try {
    std::error_code ignored;
    std::ifstream stream(file, std::ios::binary);
    // A directory opens fine on Linux and only fails on reading; report both the same way.
    if (!stream || std::filesystem::is_directory(file, ignored)) {
      throwError(source_name, "", "cannot open batting config file");
    }
    std::ostringstream contents;
    contents << stream.rdbuf();
    if (stream.bad()) throwError(source_name, "", "cannot read batting config file");
    text = std::move(contents).str();
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& error) {
    throwError(source_name, "", fmt::format("cannot read batting config file: {}", error.what()));
  }
  return parseBattingConfig(text, source_name);
}

BattingConfig parseBattingConfig(const std::string& yaml_text, const std::string& source_name) {
  try {
    const std::vector<YAML::Node> documents = YAML::LoadAll(yaml_text);
    if (documents.empty()) throwError(source_name, "", "empty batting config file");
    if (documents.size() != 1) {
      throwError(source_name, "", fmt::format("expected one YAML document, got {}", documents.size()));
    }
    return readBattingConfig(Field(documents.front(), source_name, ""));
  } catch (const ConfigError&) {
    throw;
  } catch (const YAML::Exception& error) {
    const std::string location =
        error.mark.is_null() ? std::string()
                             : fmt::format("line {}, column {}", error.mark.line + 1, error.mark.column + 1);
    throwError(source_name, location, fmt::format("invalid YAML: {}", error.msg));
  } catch (const std::exception& error) {
    throwError(source_name, "", error.what());
  }
}

std::string formatBattingConfig(const BattingConfig& config) {
  const BattingWeights& w = config.weights;
  std::string out;
  auto to = std::back_inserter(out);
  fmt::format_to(to,
                 "# Batting problem (thesis §5.4) in the layout of problems/batting.yaml.\n"
                 "# Numbers are the shortest text that reads back exactly.\n"
                 "horizon_s: {}\n"
                 "model:\n"
                 "  substeps: {}\n"
                 "  input_hold: {}\n"
                 "task_tolerances:\n"
                 "  sphere_distance_m: {}\n"
                 "  radial_velocity_mps: {}\n",
                 formatNumber(config.horizon_s), config.model_substeps,
                 nameOf(config.input_hold, kInputHoldNames), formatNumber(config.task_tolerances.sphere_distance_m),
                 formatNumber(config.task_tolerances.radial_velocity_mps));
  fmt::format_to(to,
                 "weights:\n"
                 "  hit_position_per_m2: {}\n"
                 "  hit_velocity_s2_per_m2: {}\n"
                 "  return_position_per_rad2: {}\n"
                 "  return_velocity_s2_per_rad2: {}\n"
                 "  return_margin_s: {}\n"
                 "  terminal_scale: {}\n"
                 "  torque_per_Nm2: {}\n"
                 "  vibration_s2_per_rad2: {}\n",
                 formatNumber(w.hit_position_per_m2), formatNumber(w.hit_velocity_s2_per_m2),
                 formatNumber(w.return_position_per_rad2), formatNumber(w.return_velocity_s2_per_rad2),
                 formatNumber(w.return_margin_s), formatNumber(w.terminal_scale), formatNumber(w.torque_per_Nm2),
                 formatNumber(w.vibration_s2_per_rad2));
  appendBarrier(out, "joint_barrier", w.joint_barrier_weight, w.joint_barrier);
  appendBarrier(out, "torque_barrier", w.torque_barrier_weight, w.torque_barrier);
  fmt::format_to(to, "  command_damping_per_Nm2: {}\n", formatNumber(w.command_damping_per_Nm2));
  return out;
}

// =================================================================================================
// The problem
// =================================================================================================
namespace {

/// Checks the values no cost-term constructor sees (a config built in code skips the loader).
void checkConfig(const BattingConfig& config) {
  const auto require = [](bool ok, const char* what) {
    if (!ok) throw std::invalid_argument(std::string("BattingProblem: ") + what);
  };
  require(std::isfinite(config.horizon_s) && config.horizon_s > 0.0, "horizon_s must be positive and finite");
  require(std::isfinite(config.weights.return_margin_s) && config.weights.return_margin_s >= 0.0,
          "return_margin_s must be non-negative and finite");
  require(std::isfinite(config.weights.terminal_scale) && config.weights.terminal_scale >= 0.0,
          "terminal_scale must be non-negative and finite");
  require(config.task_tolerances.sphere_distance_m >= 0.0 && config.task_tolerances.radial_velocity_mps >= 0.0,
          "task tolerances must be non-negative");
}

int stepsOf(double duration_s, double sample_time_s) {
  return static_cast<int>(std::lround(duration_s / sample_time_s));
}

}  // namespace

BattingProblem::BattingProblem(const robot::RobotParameters& model_parameters, const BattingConfig& config,
                               Task task)
    : config_(config),
      task_(std::move(task)),
      dynamics_(robot::RigidModel(model_parameters), model_parameters.sample_time_s, config.model_substeps,
                config.input_hold) {
  checkConfig(config_);
  const double sample_time_s = dynamics_.sampleTime_s();
  horizon_steps_ = stepsOf(config_.horizon_s, sample_time_s);
  if (horizon_steps_ < 1) throw std::invalid_argument("BattingProblem: the horizon is shorter than one sample");

  const BattingWeights& w = config_.weights;
  const robot::RobotParameters& parameters = dynamics_.model().parameters();
  const robot::RigidChain& chain = dynamics_.model().chain();  // owned by dynamics_: terms point into it

  if (task_) {
    validateTask(*task_, parameters.geometry, config_.horizon_s, sample_time_s, config_.task_tolerances);
    hit_step_ = problems::hitStep(*task_, sample_time_s);
    // validateTask bounds t_d; this guards the step itself against a horizon that is not a
    // whole number of samples.
    if (hit_step_ < 1 || hit_step_ > horizon_steps_ - 1) {
      throw TaskError(fmt::format("task: t_d = {} s falls on step {}, outside the stages 1..{} of the horizon",
                                  task_->hit_time_s, hit_step_, horizon_steps_ - 1));
    }
    return_start_step_ = hit_step_ + stepsOf(w.return_margin_s, sample_time_s);
    if (w.hit_position_per_m2 != 0.0) {
      hit_position_ = std::make_unique<HitPositionCost>(chain, task_->position_m, w.hit_position_per_m2);
    }
    if (w.hit_velocity_s2_per_m2 != 0.0) {
      hit_velocity_ = std::make_unique<HitVelocityCost>(chain, task_->velocity_mps, w.hit_velocity_s2_per_m2);
    }
  } else {
    hit_step_ = -1;
    return_start_step_ = 0;
  }

  // Zero weights leave a term out (nullptr); a negative or non-finite weight reaches the term's
  // constructor, which rejects it.
  if (w.return_position_per_rad2 != 0.0 || w.return_velocity_s2_per_rad2 != 0.0) {
    return_ = std::make_unique<ReturnCost>(w.return_position_per_rad2, w.return_velocity_s2_per_rad2);
    const double s = w.terminal_scale;
    if (s != 0.0) {
      terminal_ = std::make_unique<ReturnCost>(s * w.return_position_per_rad2, s * w.return_velocity_s2_per_rad2);
    }
  }
  if (w.torque_per_Nm2 != 0.0) torque_ = std::make_unique<TorqueCost>(w.torque_per_Nm2);
  if (w.vibration_s2_per_rad2 != 0.0) vibration_ = std::make_unique<VibrationCost>(w.vibration_s2_per_rad2);
  if (w.joint_barrier_weight != 0.0) {
    joint_barrier_ = std::make_unique<JointLimitBarrier>(parameters.joints.lower_limit_rad,
                                                         parameters.joints.upper_limit_rad,
                                                         w.joint_barrier_weight, w.joint_barrier);
  }
  if (w.torque_barrier_weight != 0.0) {
    torque_barrier_ =
        std::make_unique<TorqueBarrier>(parameters.torqueLimit_Nm(), w.torque_barrier_weight, w.torque_barrier);
  }
  if (w.command_damping_per_Nm2 != 0.0) {
    damping_.assign(static_cast<std::size_t>(horizon_steps_), CommandDamping(w.command_damping_per_Nm2));
  }
}

BattingProblem::StageTerms BattingProblem::stageTerms(int n) const {
  if (n < 0 || n >= horizon_steps_) {
    throw std::out_of_range(fmt::format("BattingProblem: stage {} is outside 0..{}", n, horizon_steps_ - 1));
  }
  StageTerms terms;
  const auto add = [&terms](const CostTerm* term) {
    if (term != nullptr) terms.term[terms.count++] = term;
  };
  const bool hitting = hit_step_ >= 0;
  if (hitting && n == hit_step_) {
    add(hit_position_.get());
    add(hit_velocity_.get());
  }
  if (!hitting || n >= return_start_step_) add(return_.get());
  add(torque_.get());
  add(vibration_.get());
  add(joint_barrier_.get());
  add(torque_barrier_.get());
  if (!damping_.empty()) add(&damping_[static_cast<std::size_t>(n)]);
  return terms;
}

double BattingProblem::stageCost(int n, const State& x, const Input& u) const {
  const StageTerms terms = stageTerms(n);
  double cost = 0.0;
  for (std::size_t i = 0; i < terms.count; ++i) cost += terms.term[i]->value(x, u);
  return cost;
}

void BattingProblem::stageExpansion(int n, const State& x, const Input& u, CostExpansion& expansion) const {
  const StageTerms terms = stageTerms(n);
  expansion.setZero();
  for (std::size_t i = 0; i < terms.count; ++i) terms.term[i]->addExpansion(x, u, expansion);
}

double BattingProblem::terminalCost(const State& x) const {
  return terminal_ ? terminal_->value(x, Input::Zero()) : 0.0;
}

void BattingProblem::terminalExpansion(const State& x, CostExpansion& expansion) const {
  expansion.setZero();
  if (terminal_) terminal_->addExpansion(x, Input::Zero(), expansion);
}

double BattingProblem::totalCost(const std::vector<State>& states, const std::vector<Input>& inputs) const {
  const auto steps = static_cast<std::size_t>(horizon_steps_);
  if (states.size() != steps + 1 || inputs.size() != steps) {
    throw std::invalid_argument(fmt::format(
        "BattingProblem::totalCost: expected {} states and {} inputs (N = {}), got {} and {}", steps + 1, steps,
        steps, states.size(), inputs.size()));
  }
  double cost = 0.0;
  for (std::size_t n = 0; n < steps; ++n) cost += stageCost(static_cast<int>(n), states[n], inputs[n]);
  return cost + terminalCost(states[steps]);
}

std::vector<const CostTerm*> BattingProblem::activeTerms(int n) const {
  if (n == horizon_steps_) {
    if (terminal_) return {terminal_.get()};
    return {};
  }
  const StageTerms terms = stageTerms(n);
  return {terms.term.begin(), terms.term.begin() + static_cast<std::ptrdiff_t>(terms.count)};
}

void BattingProblem::setCommandReference(const std::vector<Input>& inputs) {
  if (inputs.size() != static_cast<std::size_t>(horizon_steps_)) {
    throw std::invalid_argument(fmt::format("BattingProblem::setCommandReference: expected {} inputs (N), got {}",
                                            horizon_steps_, inputs.size()));
  }
  for (std::size_t n = 0; n < damping_.size(); ++n) damping_[n].setReference(inputs[n]);
}

HardConstraints BattingProblem::hardConstraints(bool hit_as_equality) const {
  const robot::RobotParameters& p = parameters();
  HardConstraints constraints;
  constraints.joint_lower_rad = p.joints.lower_limit_rad;
  constraints.joint_upper_rad = p.joints.upper_limit_rad;
  constraints.torque_limit_Nm = p.torqueLimit_Nm();  // eq. (5.7)
  constraints.hit_as_equality = hit_as_equality && task_.has_value();  // no hit when waiting
  return constraints;
}

}  // namespace doggy::problems
