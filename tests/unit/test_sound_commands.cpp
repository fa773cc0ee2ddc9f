// `doggy listen` and `doggy react` (experiments/sound_reaction, docs/sound.md): each command's
// output set and summary keys, a WAV rendered from a known direction giving that angle, the
// scene statistics consistent with angles.csv, the robot turning toward people in closed loop,
// and bad input refused with one line, exit 2 and nothing written.

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "doggy/robot/parameters.hpp"
#include "doggy/sound/wav_file.hpp"
#include "sound_listening.hpp"
#include "sound_reaction.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "support/cli_fixture.hpp"

namespace {

using doggy::test::readFile;
using doggy::test::runCli;
using doggy::test::splitFields;
using doggy::test::splitLines;
namespace sound = doggy::sound;
namespace ex = doggy::experiments;

constexpr double kPi = std::numbers::pi;

class SoundCommands : public doggy::test::TempFolderTest {
 protected:
  SoundCommands() : TempFolderTest("doggy-sound-commands") {}
};

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  const auto it = std::find(header.begin(), header.end(), name);
  EXPECT_NE(it, header.end()) << name;
  return static_cast<std::size_t>(it - header.begin());
}

sound::MicrophonePair shippedPair() {
  return sound::microphonePair(*doggy::robot::loadParameters(doggy::robot::defaultParameterFile()).microphones);
}

/// Two claps from 40° left of the broadside, 4 m away (the robot at yaw 0), in a reverberant room.
sound::StereoSignal clapsFromFortyDegrees() {
  const sound::MicrophonePair pair = shippedPair();
  ex::SceneTrialSettings settings;
  settings.snr_dB = 30.0;
  const double bearing_rad = 40.0 * kPi / 180.0;
  const Eigen::Vector3d person_m(4.0 * std::cos(bearing_rad), 4.0 * std::sin(bearing_rad), 1.3);
  return ex::renderSceneSound(pair, ex::SceneSound{}, settings, person_m, 0.0, 11);
}

TEST_F(SoundCommands, ListenToAWavFromAKnownDirectionGivesThatAngle) {
  const std::filesystem::path wav = path("claps.wav");
  sound::writeStereoWav(wav, clapsFromFortyDegrees());
  const auto result = runCli({"listen", "--wav", wav.string(), "--out", path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* name : {"angles.csv", "summary.json", "angles.png", "angles.dat", "angles.gp"}) {
    EXPECT_TRUE(std::filesystem::exists(path("out") / name)) << name;
  }
  const std::vector<std::string> lines = splitLines(readFile(path("out") / "angles.csv"));
  ASSERT_GE(lines.size(), 2U);
  const std::vector<std::string> header = splitFields(lines[0]);
  for (const char* key : {"onset_time_s", "delay_s", "angle_deg", "bearing_deg", "confidence", "level_dB"}) column(header, key);
  const std::vector<std::string> first = splitFields(lines[1]);
  // The source is 1.3 m up against microphones at 1.03 m: the far-field angle of eq. (6.1) sees
  // the horizontal bearing through cos(elevation) < 1, a fraction of a degree here.
  EXPECT_NEAR(std::stod(first[column(header, "angle_deg")]), 40.0, 1.5);
  EXPECT_NEAR(std::stod(first[column(header, "onset_time_s")]), ex::kSceneSoundStart_s + 4.0 / 343.2, 0.005);
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  EXPECT_EQ(summary["sounds"].get<std::size_t>(), lines.size() - 1);
  EXPECT_GT(summary["realtime_factor"].get<double>(), 1.0);
}

TEST_F(SoundCommands, ListenToScenesIsConsistentWithItsTable) {
  const auto result = runCli({"listen", "--scene", "--trials", "6", "--snr-db", "10", "--rt60-s", "0.3", "--seed", "2",
                              "--snr-sweep", "0:10:10", "--out", path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* name : {"angles.csv", "summary.json", "estimate_vs_truth.png", "error_vs_snr.png"}) {
    EXPECT_TRUE(std::filesystem::exists(path("out") / name)) << name;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  for (const char* key : {"trials", "median_angle_error_deg", "p90_angle_error_deg", "outlier_rate_10deg", "detected_rate",
                          "realtime_factor"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  EXPECT_EQ(summary["trials"].get<int>(), 6);
  ASSERT_EQ(summary["snr_sweep"].size(), 2U);
  const std::vector<std::string> lines = splitLines(readFile(path("out") / "angles.csv"));
  ASSERT_EQ(lines.size(), 1U + 6U * 3U);  // --snr-db, then the sweep's two levels
  const std::vector<std::string> header = splitFields(lines[0]);
  std::vector<double> errors;
  for (std::size_t row = 1; row <= 6; ++row) {
    const std::vector<std::string> f = splitFields(lines[row]);
    if (f[column(header, "detected")] == "1") {
      const double error = std::stod(f[column(header, "error_deg")]);
      EXPECT_NEAR(error, std::abs(std::stod(f[column(header, "estimate_angle_deg")]) -
                                  std::stod(f[column(header, "truth_angle_deg")])), 1e-6);
      errors.push_back(error);
    }
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  EXPECT_NEAR(summary["median_angle_error_deg"].get<double>(), errors[(errors.size() - 1) / 2], 1e-6);
  EXPECT_LT(summary["median_angle_error_deg"].get<double>(), 3.0);
  EXPECT_GT(summary["realtime_factor"].get<double>(), 10.0);
}

TEST_F(SoundCommands, ReactTurnsTowardThePeople) {
  const auto result =
      runCli({"react", "--trials", "2", "--seed", "1", "--people-within-deg", "120", "--out", path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  for (const char* name : {"trials.csv", "summary.json", "reaction.png"}) {
    EXPECT_TRUE(std::filesystem::exists(path("out") / name)) << name;
  }
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  for (const char* key : {"trials", "turn_within_10deg_rate", "front_back_resolved_rate", "latency_s",
                          "median_final_yaw_error_deg", "p90_final_yaw_error_deg"}) {
    EXPECT_TRUE(summary.contains(key)) << key;
  }
  const std::vector<std::string> lines = splitLines(readFile(path("out") / "trials.csv"));
  ASSERT_EQ(lines.size(), 3U);
  const std::vector<std::string> header = splitFields(lines[0]);
  int within = 0, reachable = 0;
  for (std::size_t row = 1; row < lines.size(); ++row) {
    const std::vector<std::string> f = splitFields(lines[row]);
    ASSERT_EQ(f.size(), header.size());
    const double error = std::stod(f[column(header, "final_yaw_deg")]) - std::stod(f[column(header, "person_bearing_deg")]);
    EXPECT_NEAR(std::abs(error), std::abs(std::stod(f[column(header, "error_deg")])), 1e-6);
    if (f[column(header, "reachable")] == "1") {
      ++reachable;
      within += std::abs(error) <= 10.0 ? 1 : 0;
    }
    EXPECT_LE(std::abs(std::stod(f[column(header, "person_bearing_deg")])), 120.0);
    EXPECT_EQ(f[column(header, "run_status")], "ok");
    EXPECT_GT(std::stod(f[column(header, "latency_s")]), std::stod(f[column(header, "detection_delay_s")]));
  }
  ASSERT_GT(reachable, 0);
  EXPECT_EQ(summary["people_within_deg"].get<double>(), 120.0);
  EXPECT_EQ(summary["reachable_trials"].get<int>(), reachable);
  EXPECT_DOUBLE_EQ(summary["turn_within_10deg_rate"].get<double>(), static_cast<double>(within) / reachable);
  EXPECT_EQ(within, reachable);
  EXPECT_LT(summary["latency_s"].get<double>(), 0.1);
}

// Two microphones fold a person behind onto the front: the robot turns toward the front
// candidate, hears the second clap, finds the person behind and turns again; a person in front
// needs no second turn beyond a refinement. Both end facing the person.
TEST(SoundReaction, APersonBehindIsFoundByTurningAndListeningAgain) {
  ex::ReactionModels models{doggy::robot::loadParameters(doggy::robot::defaultParameterFile()),
                            doggy::problems::loadBattingConfig(doggy::problems::defaultBattingConfigFile())};
  ex::ReactionSettings settings;
  settings.facing_limit_rad = ex::facingLimit_rad(models, settings);
  EXPECT_GT(settings.facing_limit_rad, 90.0 * kPi / 180.0);
  EXPECT_LT(settings.facing_limit_rad, models.robot.joints.upper_limit_rad[0]);
  const auto at = [](double bearing_deg) {
    const double b = bearing_deg * kPi / 180.0;
    return Eigen::Vector3d(4.0 * std::cos(b), 4.0 * std::sin(b), 1.4);
  };
  const ex::ReactionTrial behind = ex::reactToPerson(models, settings, at(-125.0), 3);
  EXPECT_TRUE(behind.behind_at_start);
  EXPECT_NEAR(behind.first_goal_yaw_rad * 180.0 / kPi, -55.0, 3.0);  // the front candidate
  EXPECT_EQ(behind.action, ex::FrontBackAction::kBehindTurned);
  EXPECT_TRUE(behind.decision_correct);
  EXPECT_EQ(behind.turns, 2);
  EXPECT_NEAR(behind.final_goal_yaw_rad * 180.0 / kPi, -125.0, 3.0);
  const ex::ReactionTrial front = ex::reactToPerson(models, settings, at(60.0), 4);
  EXPECT_FALSE(front.behind_at_start);
  EXPECT_EQ(front.action, ex::FrontBackAction::kFront);
  EXPECT_TRUE(front.decision_correct);
  EXPECT_LT(std::abs(front.error_rad) * 180.0 / kPi, 3.0);
  EXPECT_GT(front.latency_s, front.detection_delay_s);
  EXPECT_EQ(front.run_status, "ok");
}

TEST_F(SoundCommands, BadInputIsOneLineExitTwoAndNothingWritten) {
  const std::string shipped = readFile(doggy::robot::defaultParameterFile());
  const std::filesystem::path no_microphones =
      writeFile("nomic.yaml", shipped.substr(0, shipped.find("\nmicrophones:") + 1));
  sound::StereoSignal stereo = clapsFromFortyDegrees();
  const std::filesystem::path mono = path("mono.wav");
  sound::writeMonoWav(mono, stereo.left, stereo.sample_rate_Hz);
  const std::filesystem::path garbage = writeFile("garbage.wav", "not a wav file");
  const std::vector<std::vector<std::string>> listen_cases = {
      {"--wav", mono.string()},
      {"--wav", garbage.string()},
      {"--wav", path("missing.wav").string()},
      {"--scene", "--wav", mono.string()},
      {},
      {"--scene", "--trials", "0"},
      {"--scene", "--snr-db", "x"},
      {"--scene", "--rt60-s", "5"},
      {"--scene", "--sound", "bark"},
      {"--scene", "--snr-sweep", "10:0:5"},
      {"--scene", "--snr-sweep", "0:10"},
      {"--scene", "--params", no_microphones.string()},
  };
  for (const auto& extra : listen_cases) {
    std::vector<std::string> arguments = {"listen", "--out", path("out").string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    const auto result = runCli(arguments);
    EXPECT_EQ(result.status, 2) << (extra.empty() ? "(none)" : extra.back()) << ": " << result.err;
    EXPECT_EQ(doggy::test::countLines(result.err), 1U) << result.err;
    EXPECT_FALSE(std::filesystem::exists(path("out")));
  }
  const auto mono_result = runCli({"listen", "--wav", mono.string(), "--out", path("out").string()});
  EXPECT_NE(mono_result.err.find("mono.wav"), std::string::npos) << mono_result.err;
  const std::vector<std::vector<std::string>> react_cases = {
      {"--trials", "0"}, {"--seed", "-1"}, {"--solver", "magic"}, {"--firmware", "pil"},
      {"--params", no_microphones.string()}, {"--config", garbage.string()}, {"--snr-db", "200"},
      {"--people-within-deg", "0"}, {"--people-within-deg", "181"}, {"--people-within-deg", "nan"},
  };
  for (const auto& extra : react_cases) {
    std::vector<std::string> arguments = {"react", "--out", path("out").string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    const auto result = runCli(arguments);
    EXPECT_EQ(result.status, 2) << extra.back() << ": " << result.err;
    EXPECT_EQ(doggy::test::countLines(result.err), 1U) << result.err;
    EXPECT_FALSE(std::filesystem::exists(path("out")));
  }
}

TEST_F(SoundCommands, HelpHasAnExitStatusParagraph) {
  for (const char* name : {"listen", "react"}) {
    const auto result = runCli({name, "--help"});
    EXPECT_EQ(result.status, 0);
    EXPECT_NE(result.out.find("Exit status: 0 success"), std::string::npos) << name;
  }
}

}  // namespace
