// The `doggy` command line, run in-process through runDoggy (the function main() calls): help
// and version, `doggy simulate` end to end into a temporary folder (the four result files, the
// CSV layout, summary.json keys, config.yaml round trip, seeding), the joint-limit promise of
// the default excitations, and every error path (exit status 2, one line, nothing written; a
// plant failure: exit status 1 with the outputs written).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <stdlib.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli.hpp"
#include "command.hpp"
#include "doggy/robot/parameters.hpp"
#include "output_directory.hpp"
#include "simulate_command.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;

using namespace doggy::test;  // runCli, readFile, splitLines, splitFields, countLines

/// A user error: exit status 2 and exactly one line "doggy simulate: …" on the error stream.
void expectOneLineUsageError(const CliResult& result, const std::string& fragment) {
  EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
  EXPECT_EQ(countLines(result.err), 1u) << result.err;
  EXPECT_EQ(result.err.rfind("doggy simulate: ", 0), 0u) << result.err;
  EXPECT_NE(result.err.find(fragment), std::string::npos) << result.err;
}

// clang-format off
const std::vector<std::string> kCsvHeader = {
    "time_s", "q_b1_rad", "q_b2_rad", "q1_rad", "q2_rad", "q3_rad", "dq_b1_rad_per_s",
    "dq_b2_rad_per_s", "dq1_rad_per_s", "dq2_rad_per_s", "dq3_rad_per_s", "theta1_rad",
    "theta2_rad", "theta3_rad", "dtheta1_rad_per_s", "dtheta2_rad_per_s", "dtheta3_rad_per_s",
    "pwm_command_1", "pwm_command_2", "pwm_command_3", "pwm_applied_1", "pwm_applied_2",
    "pwm_applied_3", "current_1_A", "current_2_A", "current_3_A", "motor_torque_1_Nm",
    "motor_torque_2_Nm", "motor_torque_3_Nm", "power_W", "brake_duty", "encoder_counts_1",
    "encoder_counts_2", "encoder_counts_3", "gyro_body_x_rad_per_s", "gyro_body_y_rad_per_s",
    "gyro_body_z_rad_per_s", "gyro_head_x_rad_per_s", "gyro_head_y_rad_per_s",
    "gyro_head_z_rad_per_s"};
// clang-format on

std::size_t column(const std::string& name) {
  const auto found = std::find(kCsvHeader.begin(), kCsvHeader.end(), name);
  return static_cast<std::size_t>(found - kCsvHeader.begin());
}

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
};

Csv readCsv(const fs::path& file) {
  const std::vector<std::string> lines = splitLines(readFile(file));
  Csv csv;
  if (lines.empty()) return csv;
  csv.header = splitFields(lines.front());
  for (std::size_t i = 1; i < lines.size(); ++i) {
    std::vector<double> row;
    for (const std::string& field : splitFields(lines[i])) row.push_back(std::stod(field));
    csv.rows.push_back(std::move(row));
  }
  return csv;
}

class DoggyCli : public doggy::test::TempFolderTest {
 protected:
  DoggyCli() : TempFolderTest("doggy-cli") {}

  /// The shipped parameter file with `from` replaced by `to` (which must occur).
  fs::path editedParameters(const std::string& name, const std::string& from,
                            const std::string& to) const {
    std::string text = readFile(doggy::robot::defaultParameterFile());
    const std::size_t at = text.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) text.replace(at, from.size(), to);
    return writeFile(name, text);
  }

};

// --- help and version ------------------------------------------------------------------------

TEST_F(DoggyCli, HelpListsTheSubcommands) {
  const CliResult result = runCli({"--help"});
  EXPECT_EQ(result.status, 0);
  EXPECT_NE(result.out.find("simulate"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("Subcommands"), std::string::npos) << result.out;
}

TEST_F(DoggyCli, VersionPrintsTheProjectVersion) {
  const CliResult result = runCli({"--version"});
  EXPECT_EQ(result.status, 0);
  EXPECT_EQ(result.out, "doggy 0.1.0\n");
}

TEST_F(DoggyCli, SimulateHelpStatesUnitsAndDefaults) {
  const CliResult result = runCli({"simulate", "--help"});
  EXPECT_EQ(result.status, 0);
  for (const char* text :
       {"--params", "--out", "--input", "--duration", "--model", "--coriolis", "--static-friction",
        "--sensor-noise", "--seed", "--amplitude", "default: doggy-out/simulate",
        "default: bearing", "default: 0.15", "in s", "Exit status"}) {
    EXPECT_NE(result.out.find(text), std::string::npos) << text;
  }
}

TEST_F(DoggyCli, AMissingOrUnknownSubcommandIsAUsageError) {
  for (const std::vector<std::string>& arguments :
       {std::vector<std::string>{}, std::vector<std::string>{"simulat"}}) {
    const CliResult result = runCli(arguments);
    EXPECT_EQ(result.status, 2);
    EXPECT_EQ(countLines(result.err), 1u) << result.err;
    EXPECT_EQ(result.err.rfind("doggy: ", 0), 0u) << result.err;
  }
}

// --- a short simulation, end to end ----------------------------------------------------------

TEST_F(DoggyCli, SimulateWritesConfigCsvSummaryAndPlot) {
  const fs::path out = path("out/nested");  // parents are created too
  const CliResult result = runCli({"simulate", "--duration", "1", "--out", out.string()});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* file : {"config.yaml", "simulation.csv", "summary.json", "simulation.png",
                           "simulation.gp", "simulation.dat"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  // No temporary files left behind; the one hidden file is the set's manifest.
  for (const fs::directory_entry& entry : fs::directory_iterator(out)) {
    const std::string name = entry.path().filename().string();
    if (name != ".doggy-outputs") {
      EXPECT_NE(name.front(), '.') << entry.path();
    }
  }
  // The progress log: a start line with the settings and an end line with the output path.
  EXPECT_NE(result.err.find("chirp"), std::string::npos) << result.err;
  EXPECT_NE(result.err.find(out.string()), std::string::npos) << result.err;

  // CSV: the header, then one row per 4 ms from t = 0 to t = 1 s, 40 columns each.
  const Csv csv = readCsv(out / "simulation.csv");
  EXPECT_EQ(csv.header, kCsvHeader);
  ASSERT_EQ(csv.rows.size(), 251u);
  for (std::size_t i = 0; i < csv.rows.size(); ++i) {
    ASSERT_EQ(csv.rows[i].size(), kCsvHeader.size()) << "row " << i;
    EXPECT_NEAR(csv.rows[i][0], 0.004 * static_cast<double>(i), 1e-9);
  }
  EXPECT_EQ(csv.rows.front()[column("q1_rad")], 0.0);     // starts at rest
  EXPECT_NE(csv.rows.back()[column("q3_rad")], 0.0);      // and moves
  EXPECT_EQ(csv.rows[1][column("pwm_command_3")], 0.15);  // chirp: roll starts at its crest

  // summary.json: every documented key.
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  // clang-format off
  for (const char* key :
       {"command", "doggy_version", "status", "message", "input", "amplitude_pwm", "model",
        "effects", "seed", "sample_time_s", "samples", "duration_s", "max_abs_q_rad",
        "joint_lower_limit_rad", "joint_upper_limit_rad", "joint_limit_fraction",
        "within_joint_limits", "peak_current_A", "current_limit_A", "max_bearing_deflection_rad",
        "final_energy_J", "wall_time_s", "realtime_factor"}) {
  // clang-format on
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["samples"], 251);
  EXPECT_DOUBLE_EQ(summary["duration_s"].get<double>(), 1.0);
  EXPECT_EQ(summary["model"], "bearing");
  EXPECT_EQ(summary["seed"], 1);
  EXPECT_EQ(summary["input"], "chirp");
  EXPECT_EQ(summary["effects"]["coriolis"], true);
  EXPECT_EQ(summary["effects"]["static_friction"], false);
  EXPECT_EQ(summary["effects"]["sensor_noise"], true);
  ASSERT_EQ(summary["max_abs_q_rad"].size(), 3u);
  ASSERT_EQ(summary["joint_limit_fraction"].size(), 3u);
  ASSERT_EQ(summary["peak_current_A"].size(), 3u);
  for (std::size_t joint = 0; joint < 3; ++joint) {
    const double max_q = summary["max_abs_q_rad"][joint].get<double>();
    EXPECT_GT(max_q, 0.0);
    EXPECT_NEAR(summary["joint_limit_fraction"][joint].get<double>(),
                max_q / summary["joint_upper_limit_rad"][joint].get<double>(), 1e-12);
    EXPECT_LE(summary["peak_current_A"][joint].get<double>(),
              summary["current_limit_A"].get<double>() + 1e-9);
  }
  EXPECT_GT(summary["max_bearing_deflection_rad"].get<double>(), 0.0);

  // config.yaml: every option, and robot parameters that read back to the ones used.
  const YAML::Node config = YAML::LoadFile((out / "config.yaml").string());
  EXPECT_EQ(config["command"].as<std::string>(), "simulate");
  const YAML::Node options = config["options"];
  EXPECT_EQ(options["input"].as<std::string>(), "chirp");
  EXPECT_EQ(options["duration_s"].as<double>(), 1.0);
  EXPECT_EQ(options["amplitude_pwm"].as<double>(), 0.15);
  EXPECT_EQ(options["model"].as<std::string>(), "bearing");
  EXPECT_EQ(options["coriolis"].as<std::string>(), "on");
  EXPECT_EQ(options["static_friction"].as<std::string>(), "off");
  EXPECT_EQ(options["sensor_noise"].as<std::string>(), "on");
  EXPECT_EQ(options["seed"].as<int>(), 1);
  EXPECT_EQ(fs::path(options["params"].as<std::string>()),
            fs::absolute(doggy::robot::defaultParameterFile()).lexically_normal());
  EXPECT_EQ(config["run"]["samples"].as<int>(), 251);
  const doggy::robot::RobotParameters shipped =
      doggy::robot::loadParameters(doggy::robot::defaultParameterFile());
  const doggy::robot::RobotParameters recorded =
      doggy::robot::parseParameters(YAML::Dump(config["robot_parameters"]), "config.yaml");
  EXPECT_EQ(doggy::robot::formatParameters(recorded), doggy::robot::formatParameters(shipped));

  // The plot: a PNG, and a script that draws it from the data file.
  EXPECT_EQ(readFile(out / "simulation.png").substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  const std::string script = readFile(out / "simulation.gp");
  EXPECT_NE(script.find("simulation.dat"), std::string::npos);
  EXPECT_NE(script.find("multiplot layout 2,3"), std::string::npos);
  EXPECT_EQ(splitLines(readFile(out / "simulation.dat")).size(), 252u);  // '#' header + rows
}

TEST_F(DoggyCli, TheSameSeedGivesTheSameCsv) {
  const auto run = [this](const std::string& name, const std::string& seed) {
    const CliResult result =
        runCli({"simulate", "--duration", "0.2", "--seed", seed, "--out", path(name).string()});
    EXPECT_EQ(result.status, 0) << result.err;
    return readFile(path(name) / "simulation.csv");
  };
  const std::string first = run("a", "7");
  EXPECT_EQ(run("b", "7"), first);
  EXPECT_NE(run("c", "8"), first);  // the gyro noise differs
}

TEST_F(DoggyCli, RigidModelKeepsTheBearingColumnsAtZero) {
  const fs::path out = path("rigid");
  const CliResult result = runCli({"simulate", "--model", "rigid", "--input", "steps", "--duration",
                                   "1", "--sensor-noise", "off", "--coriolis", "off",
                                   "--static-friction", "on", "--out", out.string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const Csv csv = readCsv(out / "simulation.csv");
  ASSERT_EQ(csv.rows.size(), 251u);
  for (const std::vector<double>& row : csv.rows) {
    for (const char* name : {"q_b1_rad", "q_b2_rad", "dq_b1_rad_per_s", "dq_b2_rad_per_s"}) {
      ASSERT_EQ(row[column(name)], 0.0) << name;
    }
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["model"], "rigid");
  EXPECT_EQ(summary["input"], "steps");
  EXPECT_EQ(summary["max_bearing_deflection_rad"], 0.0);
  EXPECT_EQ(summary["effects"]["static_friction"], true);
  EXPECT_EQ(summary["effects"]["sensor_noise"], false);
}

TEST_F(DoggyCli, ProfileFileDrivesThePlantWithZeroOrderHold) {
  const fs::path profile = writeFile("moves.csv",
                                     "# two steps on the pitch joint\r\n"
                                     "time_s,pwm_1,pwm_2,pwm_3\r\n"
                                     "0,0,0.1,0\r\n"
                                     "0.1,0,-0.1,0\r\n"
                                     "0.2,0,0,0\r\n");
  const fs::path out = path("profile");
  const CliResult result = runCli({"simulate", "--input", profile.string(), "--out", out.string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const Csv csv = readCsv(out / "simulation.csv");
  // Duration: last row + one sample = 0.204 s, so 51 intervals and 52 rows.
  ASSERT_EQ(csv.rows.size(), 52u);
  // Row n holds the command of the interval that ends at it, i.e. the profile at t_{n−1}.
  for (std::size_t n = 1; n < csv.rows.size(); ++n) {
    const double t_start = 0.004 * static_cast<double>(n - 1);
    const double expected = t_start < 0.1 - 1e-9 ? 0.1 : (t_start < 0.2 - 1e-9 ? -0.1 : 0.0);
    EXPECT_EQ(csv.rows[n][column("pwm_command_2")], expected) << "row " << n;
    EXPECT_EQ(csv.rows[n][column("pwm_command_1")], 0.0);
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_TRUE(summary["amplitude_pwm"].is_null());
  EXPECT_NEAR(summary["duration_s"].get<double>(), 0.204, 1e-12);
  const YAML::Node config = YAML::LoadFile((out / "config.yaml").string());
  EXPECT_EQ(config["run"]["input_kind"].as<std::string>(), "profile_file");
}

// --- the default excitations stay inside the joint limits (10 s each) -----------------------

TEST_F(DoggyCli, DefaultExcitationsStayInsideTheJointLimits) {
#ifndef NDEBUG
  // 2 × 10 s of plant simulation take about 2 s optimised but minutes at -O0 (Eigen's
  // fixed-size code is not inlined): this check runs in the release and slow presets.
  GTEST_SKIP() << "needs an optimised build (NDEBUG); run it with the release preset";
#endif
  for (const char* input : {"chirp", "steps"}) {
    const fs::path out = path(input);
    const CliResult result = runCli({"simulate", "--input", input, "--out", out.string()});
    ASSERT_EQ(result.status, 0) << result.err;
    const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
    EXPECT_EQ(summary["samples"], 2501) << input;
    EXPECT_EQ(summary["within_joint_limits"], true) << input;
    for (std::size_t joint = 0; joint < 3; ++joint) {
      // With a margin: the model is an estimate, the default should not graze a limit.
      EXPECT_LT(summary["joint_limit_fraction"][joint].get<double>(), 0.8) << input << " " << joint;
    }
  }
}

// --- user errors: exit status 2, one line, nothing written -----------------------------------

TEST_F(DoggyCli, NegativeInertiaInTheParameterFile) {
  const fs::path params =
      editedParameters("negative.yaml", "motor_inertia_kgm2: [0.30", "motor_inertia_kgm2: [-0.30");
  const fs::path out = path("out");
  const CliResult result = runCli({"simulate", "--params", params.string(), "--out", out.string()});
  expectOneLineUsageError(result, "joints.motor_inertia_kgm2[0]");
  EXPECT_NE(result.err.find(params.string()), std::string::npos) << result.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(DoggyCli, NegativePartInertiaInTheParameterFile) {
  const fs::path params =
      editedParameters("negative_part.yaml", "inertia_about_com_kgm2: [0.20, 0.20, 0.25",
                       "inertia_about_com_kgm2: [-0.20, 0.20, 0.25");
  const fs::path out = path("out");
  const CliResult result = runCli({"simulate", "--params", params.string(), "--out", out.string()});
  expectOneLineUsageError(result, params.string());
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(DoggyCli, MissingKeyInTheParameterFile) {
  const fs::path params =
      editedParameters("missing.yaml", "brake_resistance_ohm: 10.0", "# brake_resistance_ohm");
  const fs::path out = path("out");
  const CliResult result = runCli({"simulate", "--params", params.string(), "--out", out.string()});
  expectOneLineUsageError(result, "brake_resistance_ohm");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(DoggyCli, UnreadableParameterFile) {
  const fs::path out = path("out");
  const CliResult result =
      runCli({"simulate", "--params", path("nothing.yaml").string(), "--out", out.string()});
  expectOneLineUsageError(result, "nothing.yaml");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(DoggyCli, BadOptionValues) {
  const fs::path out = path("out");
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--model", "flexible"}, "--model: must be rigid or bearing, got 'flexible'"},
      {{"--coriolis", "yes"}, "--coriolis: must be on or off"},
      {{"--static-friction", "1"}, "--static-friction: must be on or off"},
      {{"--sensor-noise", "true"}, "--sensor-noise: must be on or off"},
      {{"--seed", "-1"}, "--seed: must be a non-negative integer"},
      {{"--seed", "x"}, "--seed"},
      {{"--amplitude", "0"}, "--amplitude: must be in (0, 1]"},
      {{"--amplitude", "1.5"}, "--amplitude: must be in (0, 1]"},
      {{"--duration", "0"}, "--duration: must be in (0, 3600] s"},
      {{"--duration", "ten"}, "--duration"},
      {{"--input", "sweep"},
       "--input: 'sweep' is neither a built-in excitation (chirp, steps, zero, calibration)"},
      {{"--frequency", "3"}, "--frequency"},
  };
  for (const auto& [options, fragment] : cases) {
    std::vector<std::string> arguments = {"simulate", "--out", out.string()};
    arguments.insert(arguments.end(), options.begin(), options.end());
    SCOPED_TRACE(options.front());
    expectOneLineUsageError(runCli(arguments), fragment);
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST_F(DoggyCli, BadModelThroughTheEntryFunction) {
  doggy::experiments::SimulateOptions options;
  options.model = "elastic";
  options.common.out_dir = path("out");
  std::ostringstream out, err;
  const int status = doggy::experiments::runSimulate(options, {out, err});
  EXPECT_EQ(status, 2);
  EXPECT_EQ(err.str(), "doggy simulate: --model: must be rigid or bearing, got 'elastic'\n");
  EXPECT_FALSE(fs::exists(path("out")));
}

TEST_F(DoggyCli, BadProfileFileNamesFileAndLine) {
  const fs::path profile = writeFile("bad.csv", "time_s,pwm_1,pwm_2,pwm_3\n0,0,0,0\n0.5,0,1.5,0\n");
  const fs::path out = path("out");
  const CliResult result = runCli({"simulate", "--input", profile.string(), "--out", out.string()});
  expectOneLineUsageError(result, profile.string() + ":3: pwm_2: must be in [-1, 1], got 1.5");
  EXPECT_FALSE(fs::exists(out));
}

TEST_F(DoggyCli, OutputPathThatIsAFile) {
  const fs::path file = writeFile("taken", "not a folder");
  const CliResult result = runCli({"simulate", "--duration", "0.1", "--out", file.string()});
  expectOneLineUsageError(result, "exists and is not a folder");
  EXPECT_EQ(readFile(file), "not a folder");
}

TEST_F(DoggyCli, MissingGnuplotNamesTheDebianPackage) {
  const char* previous = std::getenv("PATH");
  const std::optional<std::string> saved =
      previous != nullptr ? std::optional<std::string>(previous) : std::nullopt;
  ::setenv("PATH", path("empty-bin").c_str(), 1);
  const fs::path out = path("out");
  const CliResult result = runCli({"simulate", "--duration", "0.1", "--out", out.string()});
  if (saved) {
    ::setenv("PATH", saved->c_str(), 1);
  } else {
    ::unsetenv("PATH");
  }
  expectOneLineUsageError(result, "gnuplot-nox");
  EXPECT_FALSE(fs::exists(out));
}

// --- a plant failure: exit status 1, outputs written with the failure recorded --------------

TEST_F(DoggyCli, PlantFailureWritesTheOutputsAndExitsWithOne) {
  // Inside the accepted ranges but absurd: motors of 1e-30 kg m² on 1e6 N m/rad belts oscillate
  // at 10¹⁸ rad/s; CVODE's corrector fails in the first step (a 1e200 V supply did it before the
  // plausible ranges of docs/parameters.md refused such a file).
  const fs::path stiff =
      editedParameters("stiff.yaml", "belt_stiffness_Nm_per_rad: [200.0, 230.0, 230.0]",
                       "belt_stiffness_Nm_per_rad: [1e6, 1e6, 1e6]");
  std::string text = readFile(stiff);
  text.replace(text.find("motor_inertia_kgm2: [0.30, 0.25, 0.25]"), 39, "motor_inertia_kgm2: [1e-30, 1e-30, 1e-30]");
  const fs::path params = writeFile("huge.yaml", text);
  const fs::path out = path("out");
  const CliResult result =
      runCli({"simulate", "--params", params.string(), "--duration", "0.1", "--out", out.string()});
  EXPECT_EQ(result.status, doggy::experiments::kExitFailure) << result.err;
  for (const char* file : {"config.yaml", "simulation.csv", "summary.json", "simulation.png"}) {
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "solver failure");
  EXPECT_FALSE(summary["message"].get<std::string>().empty());
  EXPECT_EQ(summary["samples"].get<std::size_t>(), readCsv(out / "simulation.csv").rows.size());
}

// --- nothing outside the output is replaced (issue 15 §3) -------------------------------------

/// The hidden temporary files AtomicFile leaves if it fails to clean up (".NAME.tmp-PID-N").
std::vector<std::string> temporaryFilesIn(const fs::path& folder) {
  std::vector<std::string> found;
  for (const fs::directory_entry& entry : fs::directory_iterator(folder)) {
    const std::string name = entry.path().filename().string();
    if (name.find(".tmp-") != std::string::npos) found.push_back(name);
  }
  return found;
}

/// A user error of `command`: exit status 2 and one line "doggy COMMAND: …" holding `fragments`.
void expectOneLineUsageError(const CliResult& result, const std::string& command,
                             const std::vector<std::string>& fragments) {
  EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << result.err;
  EXPECT_EQ(countLines(result.err), 1u) << result.err;
  EXPECT_EQ(result.err.rfind("doggy " + command + ": ", 0), 0u) << result.err;
  for (const std::string& fragment : fragments) {
    EXPECT_NE(result.err.find(fragment), std::string::npos) << fragment << " in " << result.err;
  }
}

// `--force` replaces a regular file only: a link (here to a regular file) given as --out stays a
// link to the untouched file, and no temporary file is left beside it.
TEST_F(DoggyCli, TasksGenerateForceRefusesASymbolicLink) {
  const fs::path victim = writeFile("victim.txt", "keep me");
  const fs::path link = path("tasks.csv");
  fs::create_symlink(victim, link);
  const CliResult result = runCli({"tasks", "generate", "--n", "5", "--out", link.string(), "--force"});
  expectOneLineUsageError(result, "tasks generate", {link.string(), "is a symbolic link"});
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link)));
  EXPECT_EQ(fs::read_symlink(link), victim);
  EXPECT_EQ(readFile(victim), "keep me");
  EXPECT_TRUE(temporaryFilesIn(root_).empty());
}

// A fifo (standing in for a device node, which a test must not create) is not replaced either.
TEST_F(DoggyCli, TasksGenerateForceRefusesAFifo) {
  const fs::path fifo = path("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const CliResult result = runCli({"tasks", "generate", "--n", "5", "--out", fifo.string(), "--force"});
  expectOneLineUsageError(result, "tasks generate", {fifo.string(), "is a fifo"});
  EXPECT_TRUE(fs::is_fifo(fs::symlink_status(fifo)));
  EXPECT_TRUE(temporaryFilesIn(root_).empty());
  // Without --force the same refusal (not "pass --force", which would not help).
  const CliResult unforced = runCli({"tasks", "generate", "--n", "5", "--out", fifo.string()});
  expectOneLineUsageError(unforced, "tasks generate", {fifo.string(), "is a fifo"});
}

// An --out folder that is a link (even to a folder) or a fifo is refused up front: exit 2, one
// line, nothing written where it points.
TEST_F(DoggyCli, AnOutputFolderThatIsALinkOrAFifoIsRefused) {
  const fs::path real = path("real");
  fs::create_directory(real);
  const fs::path link = path("link");
  fs::create_directory_symlink(real, link);
  for (const std::string& given : std::vector<std::string>{link.string(), link.string() + "/"}) {
    SCOPED_TRACE(given);
    const CliResult result = runCli({"simulate", "--duration", "0.1", "--out", given});
    expectOneLineUsageError(result, "simulate", {link.string(), "is a symbolic link"});
    EXPECT_TRUE(fs::is_empty(real));
  }
  const fs::path fifo = path("pipe");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const CliResult result = runCli({"simulate", "--duration", "0.1", "--out", fifo.string()});
  expectOneLineUsageError(result, "simulate", {fifo.string(), "exists and is not a folder (it is a fifo)"});
  EXPECT_TRUE(fs::is_fifo(fs::symlink_status(fifo)));
}

// A link planted in an output folder where a result file goes is refused, not written through
// or replaced: the file it points to and the link stay as they were, no temporary is left.
TEST_F(DoggyCli, ALinkInsideTheOutputFolderIsNotReplaced) {
  const fs::path victim = writeFile("victim.txt", "keep me");
  const fs::path out = path("out");
  fs::create_directory(out);
  fs::create_symlink(victim, out / "summary.json");
  const CliResult result = runCli({"simulate", "--duration", "0.1", "--out", out.string()});
  EXPECT_EQ(result.status, doggy::experiments::kExitFailure) << result.err;
  EXPECT_NE(result.err.find("doggy simulate: " + (out / "summary.json").string() + ": is a symbolic link"),
            std::string::npos)
      << result.err;
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(out / "summary.json")));
  EXPECT_EQ(readFile(victim), "keep me");
  EXPECT_TRUE(temporaryFilesIn(out).empty());
}

// The same for a plot: gnuplot draws into a temporary file, which does not replace a link planted
// as the PNG.
TEST_F(DoggyCli, ALinkPlantedAsAPlotIsNotReplaced) {
  const fs::path victim = writeFile("victim.png", "keep me");
  const fs::path out = path("out");
  fs::create_directory(out);
  fs::create_symlink(victim, out / "simulation.png");
  const CliResult result = runCli({"simulate", "--duration", "0.1", "--out", out.string()});
  EXPECT_EQ(result.status, doggy::experiments::kExitFailure) << result.err;
  EXPECT_NE(result.err.find((out / "simulation.png").string() + ": is a symbolic link"), std::string::npos)
      << result.err;
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(out / "simulation.png")));
  EXPECT_EQ(readFile(victim), "keep me");
  EXPECT_TRUE(temporaryFilesIn(out).empty());
}

// The check is made again just before the set is published: a link that appears in the output
// folder while the set is written is not replaced either, and the staging folder is removed.
TEST_F(DoggyCli, TheOutputSetRefusesALinkThatAppearsBeforeTheCommit) {
  const fs::path victim = writeFile("victim.txt", "keep me");
  const fs::path out = path("out");
  {
    doggy::experiments::OutputDirectory dir = doggy::experiments::OutputDirectory::create(out);
    dir.writeFile("result.txt", "new contents");
    fs::create_symlink(victim, out / "result.txt");
    EXPECT_THROW(dir.commit(), doggy::experiments::OutputError);
  }
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(out / "result.txt")));
  EXPECT_EQ(readFile(victim), "keep me");
  EXPECT_TRUE(temporaryFilesIn(out).empty());
  EXPECT_EQ(std::distance(fs::directory_iterator(out), fs::directory_iterator()), 1) << "a staging folder is left";
  // A regular file there is replaced as before.
  fs::remove(out / "result.txt");
  for (const char* contents : {"old", "new"}) {
    doggy::experiments::OutputDirectory dir = doggy::experiments::OutputDirectory::create(out);
    dir.writeFile("result.txt", contents);
    dir.commit();
  }
  EXPECT_EQ(readFile(out / "result.txt"), "new");
}

// An AtomicFile alone (doggy tasks generate's one file) checks its target again before the rename.
TEST_F(DoggyCli, AtomicFileRefusesALinkThatAppearsBeforeTheRename) {
  const fs::path victim = writeFile("victim.txt", "keep me");
  const fs::path target = path("result.txt");
  {
    doggy::experiments::AtomicFile file(target);
    file.write("new contents");
    fs::create_symlink(victim, target);
    EXPECT_THROW(file.commit(), doggy::experiments::OutputError);
  }
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(target)));
  EXPECT_EQ(readFile(victim), "keep me");
  EXPECT_TRUE(temporaryFilesIn(root_).empty());
}

// --- nothing silently changed (issue 15 §4) ---------------------------------------------------

// A seed past 2^64 - 1 was clamped to it (two seeds, one run); now refused with the range.
TEST_F(DoggyCli, ASeedOutOfRangeIsRefusedNotClamped) {
  const fs::path file = path("tasks.csv");
  for (const std::string seed : {"99999999999999999999999", "18446744073709551616"}) {
    SCOPED_TRACE(seed);
    const CliResult result = runCli({"tasks", "generate", "--n", "2", "--seed", seed, "--out", file.string()});
    expectOneLineUsageError(result, "tasks generate",
                            {"--seed", "must be a non-negative integer in [0, 18446744073709551615]", seed});
    EXPECT_FALSE(fs::exists(file));
  }
  const CliResult simulate =
      runCli({"simulate", "--seed", "99999999999999999999999", "--out", path("sim").string()});
  expectOneLineUsageError(simulate, "simulate", {"--seed", "[0, 18446744073709551615]"});
  EXPECT_FALSE(fs::exists(path("sim")));
  // A leading zero was read as octal ("010" gave seed 8): refused too.
  const CliResult octal = runCli({"tasks", "generate", "--n", "2", "--seed", "010", "--out", file.string()});
  expectOneLineUsageError(octal, "tasks generate", {"--seed", "without leading zeros, got '010'"});
  EXPECT_FALSE(fs::exists(file));
  // The largest seed and 0 are accepted.
  for (const std::string seed : {"18446744073709551615", "0"}) {
    ASSERT_EQ(runCli({"tasks", "generate", "--n", "2", "--seed", seed, "--out", file.string(), "--force"}).status, 0);
    EXPECT_NE(readFile(file).find("--seed " + seed + "\n"), std::string::npos);
  }
}

// --t-d '' was read as 0 s (and then reported as a task outside the horizon); now it is refused
// as what it is, naming the option.
TEST_F(DoggyCli, AnEmptyOrNonNumericHitTimeIsRefused) {
  for (const std::string value : {"", " ", "abc", "0.5s", "nan"}) {
    SCOPED_TRACE("'" + value + "'");
    const CliResult result = runCli({"bat", "--t-d", value, "--out", path("bat").string()});
    expectOneLineUsageError(result, "bat", {"--t-d: must be a finite time in s, got '" + value + "'"});
    EXPECT_FALSE(fs::exists(path("bat")));
  }
}

// Issue 15 §4: CLI11 reads an empty value as 0 (bench --jobs '' meant one job per core) or an
// empty path; every option refuses it, and the size-like ones are bounded.
TEST_F(DoggyCli, EmptyValuesAndUnboundedSizesAreRefused) {
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"bench", "--jobs", ""}, "doggy bench: --jobs: expected a value, got ''"},
      {{"simulate", "--duration", ""}, "doggy simulate: --duration: expected a value, got ''"},
      {{"bat", "--out", ""}, "doggy bat: --out: expected a value, got ''"},
      {{"calibrate", "--log", "x.csv", "--threads", "100000"}, "doggy calibrate: --threads: must be in [0, 256]"},
      {{"bench", "--jobs", "100000"}, "--jobs: must be in [0, 256]"},
  };
  for (const auto& [arguments, message] : cases) {
    std::vector<std::string> with_out = arguments;
    if (arguments[1] != "--out") with_out.insert(with_out.end(), {"--out", path("out").string()});
    const CliResult result = runCli(with_out);
    EXPECT_EQ(result.status, doggy::experiments::kExitUsage) << arguments[0] << " " << arguments[1];
    EXPECT_EQ(splitLines(result.err).size(), 1U) << result.err;
    EXPECT_NE(result.err.find(message), std::string::npos) << result.err;
    EXPECT_FALSE(fs::exists(path("out")));
  }
}

}  // namespace
