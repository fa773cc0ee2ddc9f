// `doggy bench --scaling`, run in-process through runDoggy: a small study of tloc and tloc-ls
// (every output file, the scaling.csv layout, the summary.json keys, the fitted exponent against
// a slope computed here from the CSV), TLOC's time growing about linearly with the horizon, the
// task family (t_d at Table 5.1's fraction of the horizon), and the user errors (exit status 2,
// one line, nothing written).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "bench_scaling.hpp"
#include "command.hpp"
#include "support/cli_fixture.hpp"
#include "support/thesis_task.hpp"

namespace {

namespace fs = std::filesystem;

using namespace doggy::test;  // runCli, readFile, splitLines, splitFields, countLines

const std::vector<std::string> kScalingColumns = {"solver",          "horizon_steps",   "horizon_s",
                                                  "hit_time_s",      "status",          "iterations",
                                                  "median_solve_cpu_s", "min_solve_cpu_s", "max_solve_cpu_s",
                                                  "median_solve_wall_s", "cost"};

/// The least-squares slope of log t against log N, by the normal equations of the line
/// log t = a + b log N (written out here, not the command's logLogSlope).
double slopeOf(const std::vector<std::map<std::string, std::string>>& rows, const std::string& solver) {
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0;
  for (const auto& row : rows) {
    if (row.at("solver") != solver) continue;
    const double x = std::log(std::stod(row.at("horizon_steps")));
    const double y = std::log(std::stod(row.at("median_solve_cpu_s")));
    n += 1;
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

class DoggyBenchScaling : public TempFolderTest {
 protected:
  DoggyBenchScaling() : TempFolderTest("doggy-bench-scaling") {}

  CliResult runScaling(const fs::path& out, const std::vector<std::string>& extra) const {
    std::vector<std::string> arguments = {"bench", "--scaling", "--out", out.string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    return runCli(arguments);
  }

  void expectUsageError(const std::vector<std::string>& extra, const std::string& fragment) const {
    const fs::path out = path("rejected");
    const CliResult result = runScaling(out, extra);
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_EQ(result.err.rfind("doggy bench: ", 0), 0u) << result.err;
    EXPECT_NE(result.err.find(fragment), std::string::npos) << "expected '" << fragment << "' in " << result.err;
    EXPECT_FALSE(fs::exists(out)) << "an output folder was created for " << result.err;
  }
};

TEST_F(DoggyBenchScaling, TwoSolversThreeHorizonsWriteEveryOutput) {
  const fs::path out = path("out");
  const CliResult result = runScaling(out, {"--solvers", "tloc,tloc-ls", "--horizons", "200,50,100", "--repeats", "2"});
  ASSERT_EQ(result.status, doggy::experiments::kExitOk) << result.err;
  for (const char* name : {"scaling.csv", "summary.json", "scaling.png", "scaling.dat", "scaling.gp", "config.yaml"}) {
    EXPECT_TRUE(fs::is_regular_file(out / name)) << name;
  }
  EXPECT_NE(result.err.find("[6/6] tloc-ls N = 200"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find("ETA"), std::string::npos) << result.err;

  const std::vector<std::string> lines = splitLines(readFile(out / "scaling.csv"));
  ASSERT_EQ(lines.size(), 7u);
  EXPECT_EQ(splitFields(lines[0]), kScalingColumns);
  const auto rows = readCsvRows(out / "scaling.csv");
  // Solvers in --solvers order, horizons ascending; t_d at 60 % of the horizon (Table 5.1 at 1 s).
  const std::vector<int> expected_steps = {50, 100, 200, 50, 100, 200};
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].at("solver"), i < 3 ? "tloc" : "tloc-ls");
    const int steps = std::stoi(rows[i].at("horizon_steps"));
    EXPECT_EQ(steps, expected_steps[i]);
    EXPECT_NEAR(std::stod(rows[i].at("horizon_s")), 0.004 * steps, 1e-12);
    EXPECT_NEAR(std::stod(rows[i].at("hit_time_s")), 0.6 * 0.004 * steps, 1e-12);
    EXPECT_GT(std::stod(rows[i].at("median_solve_cpu_s")), 0.0);
    EXPECT_LE(std::stod(rows[i].at("min_solve_cpu_s")), std::stod(rows[i].at("median_solve_cpu_s")));
    EXPECT_LE(std::stod(rows[i].at("median_solve_cpu_s")), std::stod(rows[i].at("max_solve_cpu_s")));
    EXPECT_GT(std::stoi(rows[i].at("iterations")), 0);
  }

  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  // nlohmann::json sorts its keys: the file's own order is checked on its text below.
  for (const char* key : {"command", "mode", "doggy_version", "status", "message", "repeats", "sample_time_s",
                          "horizon_steps", "hit_time_fraction", "position_m", "velocity_mps", "timing",
                          "solver_names", "solvers", "wall_time_s"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  const std::string text = readFile(out / "summary.json");
  EXPECT_LT(text.find("\"command\""), text.find("\"mode\""));
  EXPECT_LT(text.find("\"solver_names\""), text.find("\"wall_time_s\""));
  EXPECT_EQ(summary["mode"], "scaling");
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["horizon_steps"], (std::vector<int>{50, 100, 200}));
  EXPECT_DOUBLE_EQ(summary["hit_time_fraction"].get<double>(), 0.6);
  EXPECT_EQ(summary["solver_names"], (std::vector<std::string>{"tloc", "tloc-ls"}));
  for (const std::string solver : {"tloc", "tloc-ls"}) {
    const nlohmann::json& fit = summary["solvers"][solver];
    EXPECT_EQ(fit["fitted_horizon_steps"], (std::vector<int>{50, 100, 200})) << solver;
    EXPECT_TRUE(fit["failed_horizon_steps"].empty()) << solver;
    ASSERT_TRUE(fit["exponent"].is_number()) << solver;
    ASSERT_TRUE(fit["per_iteration_exponent"].is_number()) << solver;
    // The CSV prints 9 significant digits; the fit over them agrees to about that.
    EXPECT_NEAR(fit["exponent"].get<double>(), slopeOf(rows, solver), 1e-6) << solver;
  }
  EXPECT_NE(readFile(out / "scaling.gp").find("set logscale xy"), std::string::npos);
}

// The thesis' TLOC is a Riccati recursion over the horizon: a fixed four iterations, each linear
// in N. A quadratic cost (exponent 2) or a constant one (0) fails the loose bound.
TEST_F(DoggyBenchScaling, TlocTimeGrowsAboutLinearly) {
  const fs::path out = path("tloc");
  const CliResult result = runScaling(out, {"--solvers", "tloc", "--horizons", "100,200,400", "--repeats", "5"});
  ASSERT_EQ(result.status, doggy::experiments::kExitOk) << result.err;
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  const double exponent = summary["solvers"]["tloc"]["exponent"].get<double>();
  EXPECT_GT(exponent, 0.7) << readFile(out / "scaling.csv");
  EXPECT_LT(exponent, 1.4) << readFile(out / "scaling.csv");
}

TEST_F(DoggyBenchScaling, TheTaskFamilyIsTable51AtN250) {
  const doggy::problems::HitTask table = thesisTask();
  const doggy::problems::HitTask scaled = doggy::experiments::scalingTask(table, 0.6, 250, 0.004);
  EXPECT_NEAR(scaled.hit_time_s, 0.6, 1e-12);
  EXPECT_EQ(scaled.position_m, table.position_m);
  EXPECT_EQ(scaled.velocity_mps, table.velocity_mps);
  // Rounded to a sample: 0.6 · 55 = 33 steps, 0.6 · 57 = 34.2 → 34.
  EXPECT_NEAR(doggy::experiments::scalingTask(table, 0.6, 55, 0.004).hit_time_s, 33 * 0.004, 1e-12);
  EXPECT_NEAR(doggy::experiments::scalingTask(table, 0.6, 57, 0.004).hit_time_s, 34 * 0.004, 1e-12);
}

TEST_F(DoggyBenchScaling, LogLogSlopeOfAPowerLawIsItsExponent) {
  const std::vector<double> steps = {50, 100, 200, 500};
  std::vector<double> times_s;
  for (const double n : steps) times_s.push_back(3e-6 * std::pow(n, 1.7));
  EXPECT_NEAR(doggy::experiments::logLogSlope(steps, times_s), 1.7, 1e-12);
  EXPECT_TRUE(std::isnan(doggy::experiments::logLogSlope({50}, {1.0})));
}

TEST_F(DoggyBenchScaling, BadValuesAreUsageErrors) {
  expectUsageError({"--horizons", "0"}, "--horizons: a horizon must be at least 1 step, got 0");
  expectUsageError({"--horizons", "abc"}, "--horizons: 'abc' in 'abc' is not an integer number of steps");
  expectUsageError({"--horizons", "50,1e2"}, "--horizons: '1e2'");
  expectUsageError({"--horizons", "50"}, "--horizons: the fit needs at least two horizons");
  expectUsageError({"--horizons", "50,50"}, "--horizons: 50 is listed twice");
  expectUsageError({"--horizons", "10,50"}, "--horizons: 10 steps (0.04 s) is not a horizon the batting config can hold");
  expectUsageError({"--solvers", "tloc,fast"}, "--solvers: unknown solver 'fast' (registered: ");
  expectUsageError({"--solvers", "tloc,tloc"}, "--solvers: 'tloc' is listed twice");
  expectUsageError({"--repeats", "0"}, "--repeats: with --scaling must be in [1, 25], got 0");
  const fs::path short_config = writeFile("short.yaml", doggy::problems::formatBattingConfig(configWithHorizon(0.5)));
  expectUsageError({"--config", short_config.string()}, "--config: horizon_s = 0.5 s in ");
  expectUsageError({"--mode", "mpc"}, "excludes");
  expectUsageError({"--random", "3"}, "excludes");
}

TEST_F(DoggyBenchScaling, HorizonsNeedScaling) {
  const fs::path out = path("rejected");
  const CliResult result = runCli({"bench", "--horizons", "50,100", "--out", out.string()});
  EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
  EXPECT_EQ(countLines(result.err), 1u) << result.err;
  EXPECT_NE(result.err.find("--horizons"), std::string::npos) << result.err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
