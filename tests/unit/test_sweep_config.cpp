// The sweep config (experiments/campaigns/sweep_config.hpp): the three designs and their points, the
// evaluation list, the keys' stability and identity, and every kind of bad input rejected with
// a message naming the key (label sanitize: this is a parser).
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "doggy/robot/parameters.hpp"
#include "support/cli_fixture.hpp"
#include "sweep_config.hpp"

namespace {

namespace fs = std::filesystem;
using doggy::experiments::designPoints;
using doggy::experiments::parseSweepConfig;
using doggy::experiments::SweepConfig;
using doggy::experiments::SweepConfigError;
using doggy::experiments::sweepEvaluations;

const fs::path kSweeps = fs::path(DOGGY_SOURCE_DIR) / "experiments" / "sweeps";

class SweepConfigTest : public testing::Test {
 protected:
  SweepConfig parse(const std::string& yaml) const {
    return parseSweepConfig(yaml, "sweep.yaml", kSweeps, parameters_);
  }
  /// Parsing `yaml` (and building its evaluations) fails with a message holding every fragment.
  void expectError(const std::string& yaml, const std::vector<std::string>& fragments) const {
    try {
      const SweepConfig config = parse(yaml);
      (void)sweepEvaluations(config, designPoints(config, parameters_), parameters_);
      FAIL() << "accepted:\n" << yaml;
    } catch (const SweepConfigError& error) {
      const std::string message = error.what();
      EXPECT_EQ(message.find('\n'), std::string::npos) << message;
      for (const std::string& fragment : fragments) {
        EXPECT_NE(message.find(fragment), std::string::npos) << "expected '" << fragment << "' in: " << message;
      }
    }
  }
  doggy::robot::RobotParameters parameters_ = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
};

std::string withDesign(const std::string& design, const std::string& parameters,
                       const std::string& rest = "tasks: [tiny-tasks.csv]\nplants: [nominal]\nsolvers: [tloc]\n") {
  return "design:\n" + design + "parameters:\n" + parameters + rest;
}

TEST_F(SweepConfigTest, AGridIsTheCartesianProductWithTheLastParameterFastest) {
  const SweepConfig config = parse(withDesign("  type: grid\n",
                                              "  - name: w_p\n    values: [1.0e6, 1.0e7]\n"
                                              "  - name: torque_barrier_shape\n    values: [power, cosh]\n"
                                              "  - name: iterations\n    values: [2, 3, 4]\n"));
  const auto points = designPoints(config, parameters_);
  ASSERT_EQ(points.size(), 12U);
  EXPECT_EQ(points[0].values["w_p"], 1.0e6);
  EXPECT_EQ(points[0].values["iterations"], 2);
  EXPECT_EQ(points[1].values["iterations"], 3);
  EXPECT_EQ(points[3].values["torque_barrier_shape"], "cosh");
  EXPECT_EQ(points[6].values["w_p"], 1.0e7);
  EXPECT_EQ(points[6].config.weights.hit_position_per_m2, 1.0e7);
  EXPECT_EQ(points[3].config.weights.torque_barrier.shape, doggy::problems::BarrierShape::kCosh);
  EXPECT_EQ(points[1].overrides.iterations, 3);
  // 12 points x 2 tasks x 1 plant x 1 solver, keys distinct, index = position.
  const auto evaluations = sweepEvaluations(config, points, parameters_);
  ASSERT_EQ(evaluations.size(), 24U);
  std::set<std::string> keys;
  for (std::size_t i = 0; i < evaluations.size(); ++i) {
    EXPECT_EQ(evaluations[i].index, i);
    EXPECT_EQ(evaluations[i].key.size(), 16U);
    keys.insert(evaluations[i].key);
    const nlohmann::json settings = nlohmann::json::parse(evaluations[i].settings_json);
    EXPECT_EQ(settings.dump(), evaluations[i].settings_json) << "not canonical";
  }
  EXPECT_EQ(keys.size(), evaluations.size());
  EXPECT_EQ(evaluations[1].task, 1U);
  EXPECT_EQ(evaluations[2].point, 1U);
}

TEST_F(SweepConfigTest, RandomAndLatinHypercubePointsAreReproducibleInTheirRangesAndStratified) {
  const std::string parameters =
      "  - name: w_p\n    range: [1.0e5, 1.0e8]\n    scale: log\n"
      "  - name: gamma_x\n    range: [2, 12]\n"
      "  - name: substeps\n    range: [1, 3]\n"
      "  - name: horizon_s\n    range: [0.75, 1.0]\n";
  for (const char* type : {"random", "latin-hypercube"}) {
    const SweepConfig config = parse(withDesign(fmt::format("  type: {}\n  n: 20\n  seed: 7\n", type), parameters));
    const auto points = designPoints(config, parameters_);
    ASSERT_EQ(points.size(), 20U) << type;
    const auto again = designPoints(parse(withDesign(fmt::format("  type: {}\n  n: 20\n  seed: 7\n", type), parameters)),
                                    parameters_);
    const auto other = designPoints(parse(withDesign(fmt::format("  type: {}\n  n: 20\n  seed: 8\n", type), parameters)),
                                    parameters_);
    std::set<int> substeps;
    std::vector<int> decades(3, 0);
    for (std::size_t i = 0; i < points.size(); ++i) {
      EXPECT_EQ(points[i].values, again[i].values) << type;
      const double w_p = points[i].values["w_p"].get<double>();
      EXPECT_GE(w_p, 1.0e5);
      EXPECT_LE(w_p, 1.0e8);
      ++decades[static_cast<std::size_t>(std::min(2.0, std::floor(std::log10(w_p) - 5.0)))];
      const double gamma = points[i].values["gamma_x"].get<double>();
      EXPECT_GE(gamma, 2.0);
      EXPECT_LE(gamma, 12.0);
      substeps.insert(points[i].values["substeps"].get<int>());
      const double horizon = points[i].values["horizon_s"].get<double>();
      EXPECT_NEAR(horizon / 0.004, std::round(horizon / 0.004), 1e-9) << "horizon not on whole samples";
      EXPECT_EQ(points[i].config.horizon_s, horizon);
    }
    EXPECT_NE(points[0].values, other[0].values) << type << ": the seed changes nothing";
    EXPECT_EQ(substeps, (std::set<int>{1, 2, 3})) << type;
    // Log scale: every decade of [1e5, 1e8] is visited.
    for (const int count : decades) EXPECT_GT(count, 0) << type;
    if (std::string(type) == "latin-hypercube") {
      // One point in each of the 20 strata of gamma_x.
      std::set<int> strata;
      for (const auto& point : points) {
        strata.insert(static_cast<int>(std::floor((point.values["gamma_x"].get<double>() - 2.0) / 10.0 * 20.0)));
      }
      EXPECT_EQ(strata.size(), 20U);
    }
  }
}

TEST_F(SweepConfigTest, KeysDependOnTheSettingsOnly) {
  const std::string grid = withDesign("  type: grid\n", "  - name: w_u\n    values: [1.0e-3, 1.0e-2]\n");
  const SweepConfig config = parse(grid);
  const auto a = sweepEvaluations(config, designPoints(config, parameters_), parameters_);
  const SweepConfig reordered = parse(withDesign("  type: grid\n", "  - name: w_u\n    values: [1.0e-2, 1.0e-3]\n"));
  const auto b = sweepEvaluations(reordered, designPoints(reordered, parameters_), parameters_);
  std::set<std::string> ka, kb;
  for (const auto& e : a) ka.insert(e.key);
  for (const auto& e : b) kb.insert(e.key);
  EXPECT_EQ(ka, kb);
  EXPECT_NE(a.front().key, b.front().key);
  EXPECT_EQ(doggy::experiments::stableHash("doggy"), doggy::experiments::stableHash("doggy"));
  EXPECT_EQ(doggy::experiments::stableHash(""), "cbf29ce484222325");  // FNV-1a 64 offset basis
  // Repeated settings (a random design over two values) are one evaluation each.
  const SweepConfig repeated = parse(withDesign("  type: random\n  n: 10\n  seed: 1\n",
                                                "  - name: joint_barrier_shape\n    values: [power, cosh]\n"));
  EXPECT_EQ(sweepEvaluations(repeated, designPoints(repeated, parameters_), parameters_).size(), 4U);
}

TEST_F(SweepConfigTest, TheShippedConfigsAreValid) {
  for (const char* name : {"tiny.yaml", "example.yaml", "thousand.yaml", "game.yaml", "tiny-game.yaml"}) {
    const SweepConfig config = doggy::experiments::loadSweepConfig(kSweeps / name, parameters_);
    EXPECT_FALSE(sweepEvaluations(config, designPoints(config, parameters_), parameters_).empty()) << name;
  }
  const SweepConfig thousand = doggy::experiments::loadSweepConfig(kSweeps / "thousand.yaml", parameters_);
  EXPECT_EQ(sweepEvaluations(thousand, designPoints(thousand, parameters_), parameters_).size(), 1000U);
}

TEST_F(SweepConfigTest, AGameSweepHasOneEvaluationPerPointPlantAndSolverWithTheGameInItsSettings) {
  const SweepConfig config = parse(withDesign("  type: grid\n", "  - name: w_p\n    values: [1.0e6, 1.0e7]\n",
                                              "evaluation: game\ngame:\n  throws: 7\n  seed: 4\n  scene: clutter\n"
                                              "plants: [nominal, bearing]\nsolvers: [tloc, tloc-ls]\n"));
  EXPECT_EQ(config.evaluation, doggy::experiments::EvaluationKind::kGame);
  EXPECT_EQ(config.game.throws, 7);
  EXPECT_EQ(config.game.seed, 4U);
  EXPECT_EQ(config.game.scene, "clutter");
  EXPECT_TRUE(config.task_sets.empty());
  EXPECT_FALSE(config.game.ball_file_hash.empty());
  const auto evaluations = sweepEvaluations(config, designPoints(config, parameters_), parameters_);
  ASSERT_EQ(evaluations.size(), 2U * 2U * 2U);
  std::set<std::string> keys;
  for (const auto& e : evaluations) {
    keys.insert(e.key);
    const nlohmann::json settings = nlohmann::json::parse(e.settings_json);
    EXPECT_EQ(settings["game"]["throws"], 7);
    EXPECT_EQ(settings["game"]["scene"], "clutter");
    EXPECT_EQ(settings["mode"], "mpc");
    EXPECT_FALSE(settings.contains("task"));
  }
  EXPECT_EQ(keys.size(), evaluations.size());
  // The game is part of the sweep's identity: other throws are another sweep.
  const SweepConfig other = parse(withDesign("  type: grid\n", "  - name: w_p\n    values: [1.0e6, 1.0e7]\n",
                                             "evaluation: game\ngame:\n  throws: 7\n  seed: 5\n  scene: clutter\n"
                                             "plants: [nominal, bearing]\nsolvers: [tloc, tloc-ls]\n"));
  EXPECT_NE(doggy::experiments::sweepDescription(config, parameters_), doggy::experiments::sweepDescription(other, parameters_));
  EXPECT_NE(sweepEvaluations(other, designPoints(other, parameters_), parameters_).front().key, evaluations.front().key);
}

TEST_F(SweepConfigTest, AGameSweepRefusesBenchKeysAndBadGameKeys) {
  const std::string game = "evaluation: game\ngame:\n  throws: 3\n  seed: 1\n";
  const std::string tail = "plants: [nominal]\nsolvers: [tloc]\n";
  const std::string design = "design:\n  type: grid\nparameters: []\n";
  expectError(design + game + "tasks: [default]\n" + tail, {"tasks", "not with evaluation: game"});
  expectError(design + game + "mode: open-loop\n" + tail, {"mode", "not with evaluation: game"});
  expectError(design + game + "repeats: 2\n" + tail, {"repeats", "not with evaluation: game"});
  expectError(design + "evaluation: game\n" + tail, {"game", "missing key"});
  expectError(design + "evaluation: play\n" + tail, {"evaluation", "bench or game"});
  expectError(design + "tasks: [default]\ngame:\n  throws: 3\n  seed: 1\n" + tail, {"game", "only with evaluation: game"});
  expectError(design + "evaluation: game\ngame:\n  throws: 0\n  seed: 1\n" + tail, {"game.throws"});
  expectError(design + "evaluation: game\ngame:\n  throws: 2.5\n  seed: 1\n" + tail, {"game.throws", "integer"});
  expectError(design + "evaluation: game\ngame:\n  throws: 3\n  seed: -1\n" + tail, {"game.seed"});
  expectError(design + "evaluation: game\ngame:\n  throws: 3\n  seed: 1\n  scene: beach\n" + tail,
              {"game.scene", "plain or clutter"});
  expectError(design + "evaluation: game\ngame:\n  throws: 3\n  seed: 1\n  ball: no-such-ball.yaml\n" + tail,
              {"game.ball", "no-such-ball.yaml"});
  expectError(design + "evaluation: game\ngame:\n  throws: 3\n  seed: 1\n  held_out_seed: 2\n" + tail,
              {"game.held_out_seed", "unknown key"});
}

TEST_F(SweepConfigTest, BadInputNamesTheKey) {
  const std::string tail = "tasks: [tiny-tasks.csv]\nplants: [nominal]\nsolvers: [tloc]\n";
  expectError("design:\n  type: grid\nparameters: []\n" + tail + "colour: red\n", {"sweep.yaml", "colour", "unknown key"});
  expectError("design:\n  type: spiral\nparameters: []\n" + tail, {"design.type", "spiral"});
  expectError("design:\n  type: grid\n  n: 3\nparameters: []\n" + tail, {"design.n", "unknown key"});
  expectError("design:\n  type: random\n  seed: 1\nparameters: []\n" + tail, {"design.n", "missing key"});
  expectError("design:\n  type: random\n  n: 2.5\n  seed: 1\nparameters: []\n" + tail, {"design.n", "integer"});
  expectError(withDesign("  type: grid\n", "  - name: w_q\n    values: [1]\n"), {"parameters[0].name", "w_q", "w_p"});
  expectError(withDesign("  type: grid\n", "  - name: w_p\n    range: [1, 2]\n"), {"parameters[0].range", "grid"});
  expectError(withDesign("  type: random\n  n: 3\n  seed: 1\n", "  - name: w_p\n    range: [0, 2]\n    scale: log\n"),
              {"parameters[0].range", "log"});
  expectError(withDesign("  type: random\n  n: 3\n  seed: 1\n", "  - name: w_p\n    range: [2, 1]\n"),
              {"parameters[0].range", "low"});
  expectError(withDesign("  type: random\n  n: 3\n  seed: 1\n", "  - name: w_p\n    range: [1, 2]\n    scale: cubic\n"),
              {"parameters[0].scale", "cubic"});
  expectError(withDesign("  type: grid\n", "  - name: w_p\n    values: [-1]\n"), {"parameters[0].values[0]", "w_p"});
  expectError(withDesign("  type: grid\n", "  - name: gamma_x\n    values: [0.5]\n"),
              {"parameters[0].values[0]", "steepness"});
  expectError(withDesign("  type: grid\n", "  - name: joint_barrier_shape\n    values: [square]\n"),
              {"parameters[0].values[0]", "square"});
  expectError(withDesign("  type: grid\n", "  - name: iterations\n    values: [0]\n"), {"parameters[0].values[0]", "iterations"});
  expectError(withDesign("  type: grid\n", "  - name: substeps\n    values: [1.5]\n"), {"parameters[0].values[0]", "integer"});
  // Issue 15 §4: substeps [1e9] ran for hours (and 1e12 overflowed the int it was rounded to).
  expectError(withDesign("  type: grid\n", "  - name: substeps\n    values: [1e9]\n"),
              {"parameters[0].values[0]", "model.substeps", "[1, 16]"});
  expectError(withDesign("  type: grid\n", "  - name: substeps\n    values: [1e12]\n"), {"parameters[0].values[0]", "integer"});
  expectError(withDesign("  type: random\n  n: 3\n  seed: 1\n", "  - name: substeps\n    range: [1, 100]\n"),
              {"parameters[0].range[1]", "[1, 16]"});
  expectError(withDesign("  type: grid\n", "  - name: w_p\n    values: [1, 1]\n"), {"parameters[0].values[1]", "twice"});
  expectError(withDesign("  type: grid\n", "  - name: w_p\n    values: [1]\n  - name: w_p\n    values: [2]\n"),
              {"parameters[1].name", "twice"});
  expectError(withDesign("  type: grid\n", "  - name: w_p\n"), {"parameters[0]", "values or range"});
  expectError(withDesign("  type: grid\n", "[]\n", "tasks: [no-such.csv]\nplants: [nominal]\nsolvers: [tloc]\n"),
              {"tasks[0]", "no-such.csv"});
  expectError(withDesign("  type: grid\n", "[]\n", "tasks: [tiny-tasks.csv]\nplants: [wobbly]\nsolvers: [tloc]\n"),
              {"plants[0]", "wobbly", "bearing"});
  expectError(withDesign("  type: grid\n", "[]\n", "tasks: [tiny-tasks.csv]\nplants: [nominal]\nsolvers: [magic]\n"),
              {"solvers[0]", "magic", "tloc-ls"});
  expectError(withDesign("  type: grid\n", "[]\n", "tasks: [tiny-tasks.csv]\nplants: [nominal]\nsolvers: [tloc]\nmode: closed\n"),
              {"mode", "closed"});
  // Settings that only the evaluation shows wrong: a horizon shorter than a task's t_d, an
  // iteration count for a solver without one.
  expectError(withDesign("  type: grid\n", "  - name: horizon_s\n    values: [0.4]\n"), {"point 1", "horizon_s", "task-002"});
  expectError(withDesign("  type: grid\n", "  - name: iterations\n    values: [3]\n",
                         "tasks: [tiny-tasks.csv]\nplants: [nominal]\nsolvers: [nlopt]\n"),
              {"point 1", "nlopt", "iteration"});
  expectError("design: [grid]\n", {"design", "mapping"});
  expectError("design:\n  type: grid\nparameters: []\n" + tail + "tasks: [default]\n", {"tasks", "duplicate"});
}

}  // namespace
