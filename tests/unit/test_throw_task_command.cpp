// `doggy throw-task`: the output set, one row per throw, the same throws for the same seed, and
// bad input refused with one line and nothing written.

#include <nlohmann/json.hpp>

#include "support/cli_fixture.hpp"

namespace {

using doggy::test::readFile;
using doggy::test::runCli;
using doggy::test::splitFields;
using doggy::test::splitLines;

class ThrowTaskCommand : public doggy::test::TempFolderTest {
 protected:
  ThrowTaskCommand() : TempFolderTest("doggy-throw-task") {}
};

// Eight throws, twice: the suite also runs under the sanitizers, where the planner's grid search
// is some hundred times slower (40 throws took minutes there).
TEST_F(ThrowTaskCommand, WritesOneRowPerThrowAndASummary) {
  const auto result = runCli({"throw-task", "--seed", "3", "--throws", "8", "--out", path("out").string()});
  ASSERT_EQ(result.status, 0) << result.err;
  const std::vector<std::string> lines = splitLines(readFile(path("out") / "throws.csv"));
  ASSERT_EQ(lines.size(), 9U);
  const std::vector<std::string> header = splitFields(lines[0]);
  EXPECT_EQ(header.front(), "throw");
  EXPECT_EQ(header.back(), "reason");
  for (std::size_t i = 1; i < lines.size(); ++i) EXPECT_EQ(splitFields(lines[i]).size(), header.size()) << lines[i];
  const nlohmann::json summary = nlohmann::json::parse(readFile(path("out") / "summary.json"));
  EXPECT_EQ(summary["throws"], 8);
  int total = 0;
  for (const auto& [status, count] : summary["statuses"].items()) total += count.get<int>();
  EXPECT_EQ(total, 8);
  EXPECT_EQ(summary["tasks"], summary["statuses"]["hit"]);
  // The same seed gives the same file.
  ASSERT_EQ(runCli({"throw-task", "--seed", "3", "--throws", "8", "--out", path("again").string()}).status, 0);
  EXPECT_EQ(readFile(path("again") / "throws.csv"), readFile(path("out") / "throws.csv"));
}

TEST_F(ThrowTaskCommand, BadInputIsOneLineExitTwoAndNothingWritten) {
  const std::filesystem::path bad_ball = writeFile("ball.yaml", "ball: 3\n");
  // Pitch and roll locked near zero: no aimed throw can pass through the hitting region.
  std::string robot = readFile(std::string(DOGGY_SOURCE_DIR) + "/robot/doggy.yaml");
  for (const std::string key : {"lower_limit_rad: [", "upper_limit_rad: ["}) {
    const std::size_t at = robot.find(key);
    ASSERT_NE(at, std::string::npos);
    const std::size_t comma = robot.find(',', at), end = robot.find(']', at);
    robot.replace(comma, end - comma, key[0] == 'l' ? ", -0.001, -0.001" : ", 0.001, 0.001");
  }
  const std::filesystem::path locked = writeFile("locked.yaml", robot);
  const std::vector<std::vector<std::string>> cases = {
      {"--throws", "0"},
      {"--seed", "-1"},
      {"--ball", bad_ball.string()},
      {"--ball", path("missing.yaml").string()},
      {"--params", path("missing.yaml").string()},
      {"--config", bad_ball.string()},
      {"--params", locked.string()},
  };
  for (const auto& extra : cases) {
    std::vector<std::string> arguments = {"throw-task", "--out", path("out").string()};
    arguments.insert(arguments.end(), extra.begin(), extra.end());
    const auto result = runCli(arguments);
    EXPECT_EQ(result.status, 2) << extra[0];
    EXPECT_EQ(doggy::test::countLines(result.err), 1U) << result.err;
    EXPECT_FALSE(std::filesystem::exists(path("out"))) << extra[0];
  }
}

TEST_F(ThrowTaskCommand, HelpHasAnExitStatusParagraph) {
  const auto result = runCli({"throw-task", "--help"});
  EXPECT_EQ(result.status, 0);
  EXPECT_NE(result.out.find("Exit status: 0 success"), std::string::npos);
}

}  // namespace
