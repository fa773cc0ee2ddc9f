// doggy tune's file and objective (experiments/campaigns/tune_config.hpp): the shipped tune files and
// their defaults, every refused input naming its key, and the objective's formula on hand-made
// rows. The command end to end is test_tune_command's.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_run.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/robot/parameters.hpp"
#include "tune_config.hpp"

namespace {

namespace fs = std::filesystem;
using doggy::experiments::BenchRow;
using doggy::experiments::TuneConfigError;
using doggy::experiments::TuneObjectiveWeights;

const fs::path kTuneFolder = fs::path(DOGGY_SOURCE_DIR) / "experiments" / "tune";

const doggy::robot::RobotParameters& parameters() {
  static const doggy::robot::RobotParameters p = doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
  return p;
}

doggy::experiments::TuneConfig parse(const std::string& text) {
  return doggy::experiments::parseTuneConfig(text, "test.yaml", kTuneFolder, parameters());
}

const std::string kValid = R"(parameters:
  - {name: w_p, range: [1.0e5, 1.0e8], scale: log}
  - {name: delta, range: [0.01, 100], scale: log}
tasks: [../sweeps/tiny-tasks.csv]
held_out: [tiny-held-out.csv]
plants: [nominal]
solvers: [tloc]
tuning: {algorithm: bobyqa, max_evaluations: 5}
)";

std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  return text.replace(at, from.size(), to);
}

void expectRefused(const std::string& text, const std::string& fragment) {
  try {
    parse(text);
    ADD_FAILURE() << "accepted; expected an error with '" << fragment << "'";
  } catch (const TuneConfigError& error) {
    EXPECT_NE(std::string(error.what()).find(fragment), std::string::npos) << error.what();
  }
}

TEST(TuneConfig, ReadsTheShippedFilesAndTheirDefaults) {
  for (const char* name : {"tiny.yaml", "example.yaml"}) {
    const auto config = doggy::experiments::loadTuneConfig(kTuneFolder / name, parameters());
    EXPECT_FALSE(config.search.parameters.empty()) << name;
    EXPECT_FALSE(config.held_out.empty()) << name;
    EXPECT_FALSE(config.held_out.front().tasks.empty()) << name;
  }
  const auto config = parse(kValid);
  EXPECT_EQ(config.algorithm, doggy::experiments::TuneAlgorithm::kBobyqa);
  EXPECT_EQ(config.max_evaluations, 5);
  EXPECT_EQ(config.seed, 1u);
  EXPECT_DOUBLE_EQ(config.objective.position_scale_m, 1e-3);
  EXPECT_DOUBLE_EQ(config.objective.joint_penalty_per_rad, 1e3);
  const auto weighted = parse(kValid + "objective: {position_scale_m: 0.002, torque_penalty_per_Nm: 0}\n");
  EXPECT_DOUBLE_EQ(weighted.objective.position_scale_m, 2e-3);
  EXPECT_DOUBLE_EQ(weighted.objective.torque_penalty_per_Nm, 0.0);
}

TEST(TuneConfig, RefusesWhatItCannotSearchOrJudge) {
  expectRefused(replaced(kValid, "held_out: [tiny-held-out.csv]\n", ""), "held_out");
  expectRefused(replaced(kValid, "held_out: [tiny-held-out.csv]", "held_out: [../sweeps/tiny-tasks.csv]"),
                "training task set too");
  expectRefused(replaced(kValid, "algorithm: bobyqa", "algorithm: simplex"), "expected bobyqa, cobyla");
  expectRefused(replaced(kValid, "max_evaluations: 5", "max_evaluations: 0"), "max_evaluations");
  expectRefused(replaced(kValid, "max_evaluations: 5", "max_evaluations: 2.5"), "integer");
  expectRefused(replaced(kValid, "{name: delta, range: [0.01, 100], scale: log}", "{name: substeps, range: [1, 4]}"),
                "not real-valued");
  expectRefused(replaced(kValid, "{name: delta, range: [0.01, 100], scale: log}", "{name: delta, values: [0.1, 1]}"),
                "needs a range");
  expectRefused(replaced(kValid, "{name: delta, range: [0.01, 100], scale: log}", "{name: delta, range: [1, 1]}"),
                "empty");
  expectRefused(replaced(kValid, "tuning: {", "design: {type: grid}\ntuning: {"), "design");
  expectRefused(kValid + "objective: {position_scale_m: 0}\n", "position_scale_m");
  expectRefused(kValid + "objective: {torque_penalty: 1}\n", "torque_penalty");
  expectRefused(replaced(kValid, "tiny-held-out.csv", "no-such-file.csv"), "held_out[0]");
}

const std::string kValidGame = R"(parameters:
  - {name: w_p, range: [1.0e5, 1.0e8], scale: log}
evaluation: game
game: {throws: 5, seed: 1, held_out_seed: 2}
plants: [nominal]
solvers: [tloc]
tuning: {algorithm: cobyla, max_evaluations: 3}
)";

TEST(TuneConfig, AGameTuningTakesTheHeldOutSeedAndTheGameObjectiveKeys) {
  for (const char* name : {"game.yaml", "tiny-game.yaml"}) {
    const auto config = doggy::experiments::loadTuneConfig(kTuneFolder / name, parameters());
    EXPECT_EQ(config.search.evaluation, doggy::experiments::EvaluationKind::kGame) << name;
    EXPECT_TRUE(config.held_out.empty()) << name;
    ASSERT_TRUE(config.search.game.held_out_seed.has_value()) << name;
    EXPECT_NE(*config.search.game.held_out_seed, config.search.game.seed) << name;
  }
  const auto config = parse(kValidGame);
  EXPECT_EQ(config.search.game.throws, 5);
  EXPECT_DOUBLE_EQ(config.game_objective.miss_rate_scale, 0.01);
  EXPECT_DOUBLE_EQ(config.game_objective.landing_scale_m, 0.01);
  const auto weighted = parse(kValidGame + "objective: {landing_scale_m: 0.05, divergence_penalty: 0}\n");
  EXPECT_DOUBLE_EQ(weighted.game_objective.landing_scale_m, 0.05);
  EXPECT_DOUBLE_EQ(weighted.game_objective.divergence_penalty, 0.0);
}

TEST(TuneConfig, AGameTuningRefusesTheBenchKeys) {
  expectRefused(replaced(kValidGame, "held_out_seed: 2", "held_out_seed: 1"), "must differ from seed");
  expectRefused(replaced(kValidGame, ", held_out_seed: 2", ""), "held_out_seed");
  expectRefused(kValidGame + "held_out: [tiny-held-out.csv]\n", "not with evaluation: game");
  expectRefused(kValidGame + "objective: {position_scale_m: 0.002}\n", "position_scale_m");
  expectRefused(kValid + "objective: {landing_scale_m: 0.05}\n", "landing_scale_m");
  expectRefused(kValidGame + "objective: {miss_rate_scale: 0}\n", "miss_rate_scale");
}

TEST(TuneObjective, OnAGameIsTheDocumentedSumOfMissesLandingAndDivergences) {
  doggy::experiments::TuneGameObjectiveWeights w;  // s_h 0.01, s_l 0.01 m, c_d 1000, no landing 4 m
  const nlohmann::json game = {{"throws", 100}, {"hit_rate", 0.97}, {"median_landing_error_m", 0.08}, {"divergences", 1}};
  EXPECT_NEAR(doggy::experiments::gameObjective(game, w), 3.0 + 8.0 + 10.0, 1e-9);
  // No reachable throw, no landing (null figures): hit rate 0, the landing error no_landing_error_m.
  const nlohmann::json empty = {{"throws", 10}, {"hit_rate", nullptr}, {"median_landing_error_m", nullptr}, {"divergences", 0}};
  EXPECT_NEAR(doggy::experiments::gameObjective(empty, w), 100.0 + 400.0, 1e-9);
  w.divergence_penalty = 0.0;
  w.landing_scale_m = 0.04;
  EXPECT_NEAR(doggy::experiments::gameObjective(game, w), 3.0 + 2.0, 1e-9);
}

TEST(TuneObjective, IsTheDocumentedSumAndScoresAMissAsConfigured) {
  TuneObjectiveWeights w;  // s_p 1 mm, s_v 1 cm/s, c_u 1 per N m, c_q 1000 per rad, miss 0.1 m, 1 m/s
  BenchRow hit;
  hit.success = true;
  hit.position_error_m = 2e-3;
  hit.velocity_error_mps = 0.03;
  hit.plant_torque_over_limit_Nm = 1.5;
  hit.plant_joint_violation_rad = 0.002;
  EXPECT_NEAR(doggy::experiments::evaluationObjective(hit, w), 2.0 + 3.0 + 1.5 + 2.0, 1e-12);
  BenchRow miss = hit;
  miss.success = false;  // whatever it measured, a failed run scores the miss values
  EXPECT_NEAR(doggy::experiments::evaluationObjective(miss, w), 100.0 + 100.0 + 1.5 + 2.0, 1e-12);
  BenchRow unmeasured;  // a solve that failed: no plant run, every number NaN
  EXPECT_NEAR(doggy::experiments::evaluationObjective(unmeasured, w), 200.0, 1e-12);
  w.torque_penalty_per_Nm = 0.0;
  w.position_scale_m = 2e-3;
  EXPECT_NEAR(doggy::experiments::evaluationObjective(hit, w), 1.0 + 3.0 + 2.0, 1e-12);
}

}  // namespace
