// The calibration log file (docs/calibration.md, issue 6) as `doggy calibrate --log` reads it:
// every way a log can be unusable is refused with the file, line and reason and nothing
// written; what `doggy simulate` writes reads back to the last digit. Parsing: label sanitize.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "calibration_log_csv.hpp"
#include "support/cli_fixture.hpp"

namespace {

namespace fs = std::filesystem;
using doggy::test::readFile;
using doggy::test::runCli;

class DoggyCalibrateLog : public doggy::test::TempFolderTest {
 protected:
  DoggyCalibrateLog() : TempFolderTest("doggy-calibration-log") {}
};

// Every way a log can be unusable: exit 2, the file, line and reason named, nothing written.
TEST_F(DoggyCalibrateLog, BadLogsAreRefusedWithTheLineAndTheReason) {
  const auto simulated = runCli({"simulate", "--excitation", "calibration", "--model", "rigid", "--duration", "0.2",
                                 "--out", path("sim").string()});
  ASSERT_EQ(simulated.status, 0) << simulated.err;
  const fs::path log = path("sim") / "log.csv";
  const std::vector<std::string> lines = doggy::test::splitLines(readFile(log));
  ASSERT_GT(lines.size(), 20U);
  const std::string& header = lines[1];  // line 1 is the comment
  const auto rows = [&](std::size_t from, std::size_t to) {
    std::string text;
    for (std::size_t i = from; i < to; ++i) text += lines[i] + "\n";
    return text;
  };
  const auto replaceField = [](std::string line, std::size_t field, const std::string& value) {
    std::size_t start = 0;
    for (std::size_t i = 0; i < field; ++i) start = line.find(',', start) + 1;
    const std::size_t end = line.find(',', start);
    return line.replace(start, end - start, value);
  };
  std::string missing_column = header;
  missing_column.replace(missing_column.find("encoder_2,"), 10, "");
  std::string missing_rows;
  for (std::size_t i = 2; i < lines.size(); ++i) {
    std::string row = lines[i];
    std::size_t start = 0;
    for (int f = 0; f < 5; ++f) start = row.find(',', start) + 1;  // drop field 5 (encoder_2)
    row.erase(start, row.find(',', start) - start + 1);
    missing_rows += row + "\n";
  }
  struct Case {
    std::string name, text, expected;
  };
  const std::vector<Case> cases = {
      {"missing column", missing_column + "\n" + missing_rows, "missing column 'encoder_2'"},
      {"unknown column", replaceField(header, 3, "pwm_4") + "\n" + rows(2, lines.size()), "unknown column 'pwm_4'"},
      {"time backwards", rows(1, 10) + replaceField(lines[10], 0, "0.001") + "\n" + rows(11, lines.size()),
       ":11: time_s 0.001 does not increase"},
      {"gap", rows(1, 10) + rows(11, lines.size()), ":11: time_s 0.036 is 8 ms after line 10"},
      {"not finite", rows(1, 8) + replaceField(lines[8], 8, "nan") + "\n" + rows(9, lines.size()),
       ":9: body_gyro_y_rad_per_s: must be finite, got 'nan'"},
      {"not an integer", rows(1, 8) + replaceField(lines[8], 4, "1.5") + "\n" + rows(9, lines.size()),
       ":9: encoder_1: not an integer: '1.5'"},
      {"pwm out of range", rows(1, 8) + replaceField(lines[8], 1, "1.5") + "\n" + rows(9, lines.size()),
       ":9: pwm_1: a duty must be in [-1, 1], got 1.5"},
      {"too short", rows(1, 6), "4 rows; a calibration needs at least 10"},
  };
  for (const Case& c : cases) {
    const fs::path file = writeFile("bad.csv", "# a log\n" + c.text);
    const auto r = runCli({"calibrate", "--log", file.string(), "--out", path("never").string()});
    EXPECT_EQ(r.status, 2) << c.name;
    EXPECT_NE(r.err.find("bad.csv"), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(fs::exists(path("never"))) << c.name;
  }
}

// A --log that is not a readable file says what it is (a folder read as an empty file and said
// ":0: no header line"; a fifo blocked the open): exit 2, one line, nothing written.
TEST_F(DoggyCalibrateLog, ALogThatIsNotAFileSaysWhatItIs) {
  fs::create_directory(path("logs"));
  ASSERT_EQ(::mkfifo(path("pipe").c_str(), 0600), 0);
  struct Case {
    fs::path log;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {path("logs"), "--log: " + path("logs").string() + " is a folder, not a file"},
      {path("no-such.csv"), "--log: " + path("no-such.csv").string() + " does not exist"},
      {path("pipe"), "--log: " + path("pipe").string() + " is a fifo, not a file"},
  };
  for (const Case& c : cases) {
    const auto r = runCli({"calibrate", "--log", c.log.string(), "--out", path("never").string()});
    EXPECT_EQ(r.status, 2) << c.log;
    EXPECT_EQ(r.err, "doggy calibrate: " + c.expected + "\n");
    EXPECT_FALSE(fs::exists(path("never"))) << c.log;
  }
  // Unreadable (only testable without root, who reads anything).
  if (::geteuid() != 0) {
    const fs::path locked = writeFile("locked.csv", "time_s\n");
    fs::permissions(locked, fs::perms::none);
    const auto r = runCli({"calibrate", "--log", locked.string(), "--out", path("never").string()});
    EXPECT_EQ(r.status, 2);
    EXPECT_EQ(r.err, "doggy calibrate: --log: " + locked.string() + " cannot be read: Permission denied\n");
    EXPECT_FALSE(fs::exists(path("never")));
  }
}

// The log file format round-trips: what simulate writes, the reader gives back to the last digit.
TEST(CalibrationLogFile, WritesAndReadsTheSameNumbers) {
  doggy::calibration::CalibrationLog log;
  doggy::experiments::TrueStates truth;
  for (int n = 0; n < 12; ++n) {
    doggy::calibration::CalibrationSample s;
    s.time_s = 0.004 * n;
    s.pwm = Eigen::Vector3d(0.1 * std::sin(n), -0.2, 1.0 / 3.0);
    s.encoder_counts = {n * 7, -n, 123456789012LL};
    s.body_gyro_rad_per_s = Eigen::Vector3d::Random();
    s.head_gyro_rad_per_s = Eigen::Vector3d::Random();
    s.current_A = Eigen::Vector3d::Random();
    log.samples.push_back(s);
    truth.push_back(Eigen::Matrix<double, 16, 1>::Random());
  }
  const std::string text = doggy::experiments::formatCalibrationLog(log, &truth);
  const doggy::experiments::CalibrationLogFile back = doggy::experiments::parseCalibrationLog(text, "mem.csv", 0.004);
  ASSERT_EQ(back.log.samples.size(), log.samples.size());
  ASSERT_TRUE(back.true_states.has_value());
  for (std::size_t n = 0; n < log.samples.size(); ++n) {
    const auto& a = log.samples[n];
    const auto& b = back.log.samples[n];
    EXPECT_EQ(a.time_s, b.time_s);
    EXPECT_EQ(a.pwm, b.pwm);
    EXPECT_EQ(a.encoder_counts, b.encoder_counts);
    EXPECT_EQ(a.body_gyro_rad_per_s, b.body_gyro_rad_per_s);
    EXPECT_EQ(a.head_gyro_rad_per_s, b.head_gyro_rad_per_s);
    ASSERT_TRUE(b.current_A.has_value());
    EXPECT_EQ(*a.current_A, *b.current_A);
    EXPECT_EQ(truth[n], (*back.true_states)[n]);
  }
}

}  // namespace
