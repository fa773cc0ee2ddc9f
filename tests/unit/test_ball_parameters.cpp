// robot/ball/ball.yaml and its loader: the shipped values, and one line naming the file and the
// key for every kind of bad input.

#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "doggy/ball/ball_parameters.hpp"

namespace {

using doggy::ball::BallFileError;
using doggy::ball::BallParameters;
using doggy::ball::parseBallParameters;

std::string shippedText() {
  std::ifstream file(doggy::ball::defaultBallFile());
  std::ostringstream text;
  text << file.rdbuf();
  return text.str();
}

/// The shipped text with the first match of `pattern` replaced.
std::string edited(const std::string& pattern, const std::string& replacement) {
  const std::string text = shippedText();
  const std::string result = std::regex_replace(text, std::regex(pattern), replacement,
                                                std::regex_constants::format_first_only);
  EXPECT_NE(result, text) << "pattern not found: " << pattern;
  return result;
}

std::string errorOf(const std::string& text) {
  try {
    parseBallParameters(text, "ball.yaml");
  } catch (const BallFileError& error) {
    return error.what();
  }
  return "";
}

TEST(BallFile, DefaultIsTheOneInTheSourceTree) {
  EXPECT_EQ(doggy::ball::defaultBallFile(), std::string(DOGGY_SOURCE_DIR) + "/robot/ball/ball.yaml");
}

TEST(BallFile, ShippedFileLoads) {
  const BallParameters p = doggy::ball::loadBallParameters(doggy::ball::defaultBallFile());
  EXPECT_DOUBLE_EQ(p.ball.diameter_m, 0.09);
  EXPECT_DOUBLE_EQ(p.ball.mass_kg, 0.030);
  EXPECT_DOUBLE_EQ(p.ball.gravity().z(), -9.81);
  EXPECT_DOUBLE_EQ(p.impact.head_radius_m, 0.20);
  EXPECT_DOUBLE_EQ(p.throws.flight_time_s.min, 0.6);
  EXPECT_DOUBLE_EQ(p.throws.flight_time_s.max, 1.0);
  EXPECT_EQ(p.throws.return_target, doggy::ball::ReturnTarget::kThrower);
  // k = ρ π r² / (2 m) = 1.2 · π · 0.045² / 0.06.
  EXPECT_NEAR(p.ball.dragFactor_per_m(), 1.2 * 3.141592653589793 * 0.045 * 0.045 / 0.06, 1e-15);
}

TEST(BallFileErrors, EachNamesTheFileAndTheKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {edited("  mass_kg: 0.030", "  mass_kg: -1"), "ball.yaml: ball.mass_kg: must be positive, got -1"},
      {edited("  mass_kg: 0.030", "  mass_kg: 20"), "ball.yaml: ball.mass_kg: must be in (0, 10], got 20"},
      {edited("  mass_kg: 0.030", "  mass_kg: .nan"), "ball.yaml: ball.mass_kg: must be finite"},
      {edited("  mass_kg: 0.030", "  mass_kg: \"0.03\""), "ball.yaml: ball.mass_kg: expected a number"},
      {edited("  mass_kg: 0.030[^\\n]*\\n", ""), "ball.yaml: ball.mass_kg: missing key"},
      {edited("  mass_kg: 0.030", "  mass_kg: 0.03\n  mass_g: 30"), "ball.yaml: ball.mass_g: unknown key"},
      {edited("  mass_kg: 0.030", "  mass_kg: 0.03\n  mass_kg: 0.03"), "ball.yaml: ball.mass_kg: duplicate key"},
      {edited("normal_restitution: 0.6", "normal_restitution: 1.5"), "ball.yaml: impact.normal_restitution: must be in [0, 1]"},
      {edited("flight_time_s: \\[0.6, 1.0\\]", "flight_time_s: [1.0, 0.6]"), "ball.yaml: throws.flight_time_s: must be [min, max]"},
      {edited("flight_time_s: \\[0.6, 1.0\\]", "flight_time_s: [0.6]"), "ball.yaml: throws.flight_time_s: expected a sequence of 2 numbers"},
      {edited("return_target: thrower", "return_target: robot"), "ball.yaml: throws.return_target: must be one of thrower, point"},
      {edited("azimuth_half_range_rad: 0.7854", "azimuth_half_range_rad: 45"), "ball.yaml: throws.azimuth_half_range_rad: must be in [0, 3.14"},
      {edited("max_head_speed_mps: 4.0", "max_head_speed_mps: 0"), "ball.yaml: hitting.max_head_speed_mps: must be positive"},
      {edited("hitting:", "hitting: 3\nunused:"), "ball.yaml: hitting: expected a mapping"},
      {"", "ball.yaml: empty ball file"},
      {"ball: [1\n", "ball.yaml: line"},
  };
  for (const auto& entry : cases) {
    const std::string message = errorOf(entry.first);
    EXPECT_EQ(message.rfind(entry.second, 0), 0U) << "got: " << message << "\nexpected: " << entry.second;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  }
}

TEST(BallFileErrors, MissingFileNamesIt) {
  try {
    doggy::ball::loadBallParameters("/nonexistent/ball.yaml");
    FAIL() << "no error";
  } catch (const BallFileError& error) {
    EXPECT_STREQ(error.what(), "/nonexistent/ball.yaml: cannot open ball file");
  }
}

}  // namespace
