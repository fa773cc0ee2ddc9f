// The pwm input of `doggy simulate`: the profile file parser (every rule of the format in
// experiments/inputs/pwm_profile.hpp, with its one-line FILE:LINE messages), the zero-order hold,
// the built-in excitations and the resolution of --input/--duration/--amplitude.
#include <gtest/gtest.h>

#include <stdlib.h>

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "command.hpp"
#include "excitation.hpp"
#include "pwm_input.hpp"
#include "pwm_profile.hpp"

namespace {

using doggy::experiments::Excitation;
using doggy::experiments::excitationFromName;
using doggy::experiments::excitationPwm;
using doggy::experiments::loadPwmProfile;
using doggy::experiments::parsePwmProfile;
using doggy::experiments::PwmInput;
using doggy::experiments::PwmInputRequest;
using doggy::experiments::PwmProfile;
using doggy::experiments::PwmProfileError;
using doggy::experiments::UsageError;
using Eigen::Vector3d;

constexpr double kSampleTime_s = 0.004;

/// The message parsePwmProfile throws for `text`, or "" if it parses.
std::string parseError(const std::string& text) {
  try {
    parsePwmProfile(text, "moves.csv");
  } catch (const PwmProfileError& error) {
    return error.what();
  }
  return "";
}

class TemporaryDirectory {
 public:
  TemporaryDirectory() {
    std::string pattern = (std::filesystem::temp_directory_path() / "doggy-pwm-XXXXXX").string();
    if (::mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TemporaryDirectory() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TemporaryDirectory(const TemporaryDirectory&) = delete;
  TemporaryDirectory& operator=(const TemporaryDirectory&) = delete;

  std::filesystem::path write(const std::string& name, const std::string& contents) const {
    const std::filesystem::path file = path_ / name;
    std::ofstream(file, std::ios::binary) << contents;
    return file;
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

// --- accepted files --------------------------------------------------------------------------

TEST(PwmProfileParser, ReadsRowsWithCommentsBlankLinesAndSpaces) {
  const PwmProfile profile = parsePwmProfile(
      "# a batting move\n"
      "\n"
      "  # indented comment\n"
      "time_s, pwm_1 ,pwm_2,pwm_3\n"
      "0,0,0,0\n"
      "# between rows\n"
      " 0.5 , 0.1 , -0.2 , 0.3 \n"
      "\n"
      "1.25,1,-1,+0.5\n"
      "2,1e-1,-2.5E-1,0\n",
      "moves.csv");
  ASSERT_EQ(profile.rows(), 4u);
  EXPECT_EQ(profile.time_s(1), 0.5);
  EXPECT_EQ(profile.pwm(1), Vector3d(0.1, -0.2, 0.3));
  EXPECT_EQ(profile.pwm(2), Vector3d(1.0, -1.0, 0.5));  // the range is inclusive; '+' is fine
  EXPECT_EQ(profile.pwm(3), Vector3d(0.1, -0.25, 0.0));
  EXPECT_EQ(profile.lastTime_s(), 2.0);
  EXPECT_DOUBLE_EQ(profile.duration_s(kSampleTime_s), 2.004);
  EXPECT_DOUBLE_EQ(profile.minimumRowSpacing_s(), 0.5);
}

TEST(PwmProfileParser, AcceptsCrlfLineEndingsAByteOrderMarkAndNoFinalNewline) {
  const PwmProfile profile = parsePwmProfile(
      "\xEF\xBB\xBF# exported from a spreadsheet\r\n"
      "time_s,pwm_1,pwm_2,pwm_3\r\n"
      "0,0.25,0,0\r\n"
      "\r\n"
      "0.1,0,-0.25,0",
      "moves.csv");
  ASSERT_EQ(profile.rows(), 2u);
  EXPECT_EQ(profile.pwm(0), Vector3d(0.25, 0.0, 0.0));
  EXPECT_EQ(profile.time_s(1), 0.1);
  EXPECT_EQ(profile.pwm(1), Vector3d(0.0, -0.25, 0.0));
}

TEST(PwmProfileParser, LoadsAFileWithCrlfLineEndings) {
  const TemporaryDirectory directory;
  const std::filesystem::path file = directory.write(
      "crlf.csv", "# test\r\ntime_s,pwm_1,pwm_2,pwm_3\r\n0,0,0,0\r\n0.5,0.2,0,0\r\n");
  const PwmProfile profile = loadPwmProfile(file);
  ASSERT_EQ(profile.rows(), 2u);
  EXPECT_EQ(profile.pwm(1), Vector3d(0.2, 0.0, 0.0));
}

TEST(PwmProfileParser, ASingleRowLastsOneSample) {
  const PwmProfile profile = parsePwmProfile("time_s,pwm_1,pwm_2,pwm_3\n0,0.1,0.1,0.1\n", "x");
  EXPECT_EQ(profile.rows(), 1u);
  EXPECT_DOUBLE_EQ(profile.duration_s(kSampleTime_s), kSampleTime_s);
  EXPECT_TRUE(std::isinf(profile.minimumRowSpacing_s()));
}

// --- rejected files: one line, FILE:LINE: problem ----------------------------------------------

struct BadProfile {
  const char* what;
  std::string text;
  std::string message;  // the exact one-line message
};

class PwmProfileRejects : public testing::TestWithParam<BadProfile> {};

TEST_P(PwmProfileRejects, WithFileLineAndProblem) {
  const BadProfile& bad = GetParam();
  const std::string message = parseError(bad.text);
  EXPECT_EQ(message, bad.message) << bad.what;
  EXPECT_EQ(message.find('\n'), std::string::npos) << "one line";
}

const char* const kHeader = "time_s,pwm_1,pwm_2,pwm_3\n";

INSTANTIATE_TEST_SUITE_P(
    EveryRule, PwmProfileRejects,
    testing::Values(
        BadProfile{"empty file", "",
                   "moves.csv:1: empty file: expected the header line time_s,pwm_1,pwm_2,pwm_3"},
        BadProfile{"only comments", "# nothing\n\n# here\n",
                   "moves.csv:3: only comments or blank lines: expected the header line "
                   "time_s,pwm_1,pwm_2,pwm_3"},
        BadProfile{"missing header", "0,0,0,0\n0.1,0,0,0\n",
                   "moves.csv:1: expected the header line time_s,pwm_1,pwm_2,pwm_3, got "
                   "'0,0,0,0'"},
        BadProfile{"misspelt header", "# c\ntime,pwm_1,pwm_2,pwm_3\n0,0,0,0\n",
                   "moves.csv:2: expected the header line time_s,pwm_1,pwm_2,pwm_3, got "
                   "'time,pwm_1,pwm_2,pwm_3'"},
        BadProfile{"header missing a column", "time_s,pwm_1,pwm_2\n0,0,0\n",
                   "moves.csv:1: expected the header line time_s,pwm_1,pwm_2,pwm_3, got "
                   "'time_s,pwm_1,pwm_2'"},
        BadProfile{"header only", std::string("# c\n") + kHeader + "\n",
                   "moves.csv:2: no data rows after the header"},
        BadProfile{"row missing a column", std::string(kHeader) + "0,0,0,0\n0.1,0,0\n",
                   "moves.csv:3: expected 4 values (time_s,pwm_1,pwm_2,pwm_3), got 3"},
        BadProfile{"row with an extra column", std::string(kHeader) + "0,0,0,0,0\n",
                   "moves.csv:2: expected 4 values (time_s,pwm_1,pwm_2,pwm_3), got 5"},
        BadProfile{"non-numeric pwm", std::string(kHeader) + "0,abc,0,0\n",
                   "moves.csv:2: pwm_1: not a number: 'abc'"},
        BadProfile{"number with trailing text", std::string(kHeader) + "0,0,0.1x,0\n",
                   "moves.csv:2: pwm_2: not a number: '0.1x'"},
        BadProfile{"empty field", std::string(kHeader) + "0,0,0,\n",
                   "moves.csv:2: pwm_3: missing value"},
        BadProfile{"non-numeric time", std::string(kHeader) + "zero,0,0,0\n",
                   "moves.csv:2: time_s: not a number: 'zero'"},
        BadProfile{"nan pwm", std::string(kHeader) + "0,nan,0,0\n",
                   "moves.csv:2: pwm_1: must be finite, got 'nan'"},
        BadProfile{"infinite pwm", std::string(kHeader) + "0,0,-inf,0\n",
                   "moves.csv:2: pwm_2: must be finite, got '-inf'"},
        BadProfile{"infinite time", std::string(kHeader) + "0,0,0,0\ninf,0,0,0\n",
                   "moves.csv:3: time_s: must be finite, got 'inf'"},
        BadProfile{"overflowing number", std::string(kHeader) + "0,0,0,0\n1e400,0,0,0\n",
                   "moves.csv:3: time_s: number out of range: '1e400'"},
        BadProfile{"pwm above 1", std::string(kHeader) + "0,0,0,0\n\n0.5,0,0,1.5\n",
                   "moves.csv:4: pwm_3: must be in [-1, 1], got 1.5"},
        BadProfile{"pwm below -1", std::string(kHeader) + "0,-1.01,0,0\n",
                   "moves.csv:2: pwm_1: must be in [-1, 1], got -1.01"},
        BadProfile{"first time not 0", std::string(kHeader) + "0.1,0,0,0\n",
                   "moves.csv:2: time_s: the first row must be at 0, got 0.1"},
        BadProfile{"negative first time", std::string(kHeader) + "-0.1,0,0,0\n",
                   "moves.csv:2: time_s: the first row must be at 0, got -0.1"},
        BadProfile{"repeated time", std::string(kHeader) + "0,0,0,0\n0.5,0,0,0\n0.5,0.1,0,0\n",
                   "moves.csv:4: time_s: must be greater than the previous row's 0.5, got 0.5"},
        BadProfile{"decreasing time",
                   std::string(kHeader) + "0,0,0,0\n# c\n0.5,0,0,0\n0.25,0,0,0\n",
                   "moves.csv:5: time_s: must be greater than the previous row's 0.5, got 0.25"},
        BadProfile{"crlf line numbers",
                   "# c\r\ntime_s,pwm_1,pwm_2,pwm_3\r\n0,0,0,0\r\n0.1,2,0,0\r\n",
                   "moves.csv:4: pwm_1: must be in [-1, 1], got 2"}),
    [](const testing::TestParamInfo<BadProfile>& param_info) {
      std::string name;
      for (const char c : std::string(param_info.param.what)) {
        name += std::isalnum(static_cast<unsigned char>(c)) != 0 ? c : '_';
      }
      return name;
    });

TEST(PwmProfileParser, ReportsAnUnreadableFileByName) {
  const TemporaryDirectory directory;
  const std::filesystem::path missing = directory.path() / "missing.csv";
  try {
    loadPwmProfile(missing);
    FAIL() << "expected PwmProfileError";
  } catch (const PwmProfileError& error) {
    EXPECT_EQ(std::string(error.what()), missing.string() + ": cannot open pwm profile file");
  }
  EXPECT_THROW(loadPwmProfile(directory.path()), PwmProfileError);  // a folder
}

TEST(PwmProfileParser, ErrorsNameTheFileAsGiven) {
  const TemporaryDirectory directory;
  const std::filesystem::path file =
      directory.write("bad.csv", "time_s,pwm_1,pwm_2,pwm_3\n0,0,0,x\n");
  try {
    loadPwmProfile(file);
    FAIL() << "expected PwmProfileError";
  } catch (const PwmProfileError& error) {
    EXPECT_EQ(std::string(error.what()), file.string() + ":2: pwm_3: not a number: 'x'");
  }
}

// --- zero-order hold -------------------------------------------------------------------------

TEST(PwmProfileHold, HoldsTheLastRowAtOrBeforeTheTime) {
  const PwmProfile profile({0.0, 0.1, 0.25},
                           {Vector3d(0.1, 0, 0), Vector3d(0.2, 0, 0), Vector3d(0.3, 0, 0)});
  EXPECT_EQ(profile.commandAt(0.0)[0], 0.1);          // at a row
  EXPECT_EQ(profile.commandAt(0.05)[0], 0.1);         // between rows
  EXPECT_EQ(profile.commandAt(0.0999)[0], 0.1);       // just before the next row
  EXPECT_EQ(profile.commandAt(0.1)[0], 0.2);          // exactly at the next row
  EXPECT_EQ(profile.commandAt(0.1 - 1e-12)[0], 0.2);  // rounding below a row counts as at it
  EXPECT_EQ(profile.commandAt(0.2)[0], 0.2);
  EXPECT_EQ(profile.commandAt(0.25)[0], 0.3);   // the last row
  EXPECT_EQ(profile.commandAt(100.0)[0], 0.3);  // held after the end
  EXPECT_EQ(profile.commandAt(-1.0)[0], 0.1);   // before the start: the first row
}

TEST(PwmProfileHold, RowsAtSampleMultiplesTakeEffectAtExactlyThatSample) {
  // Rows every third sample, written as decimals the way a user would (0.012, 0.024, …); the
  // sample times n·T_s are computed in floating point, so both sides carry rounding.
  std::vector<double> times;
  std::vector<Vector3d> pwm;
  for (int row = 0; row < 200; ++row) {
    times.push_back(std::stod(std::to_string(row * 12) + "e-3"));
    pwm.emplace_back(row / 200.0, 0.0, 0.0);
  }
  const PwmProfile profile(times, pwm);
  for (int n = 0; n < 600; ++n) {
    const double t = static_cast<double>(n) * kSampleTime_s;
    EXPECT_EQ(profile.commandAt(t)[0], (n / 3) / 200.0) << "sample " << n;
  }
}

TEST(PwmProfileHold, ConstructorRejectsRowsThatBreakTheRules) {
  EXPECT_THROW(PwmProfile({}, {}), std::invalid_argument);
  EXPECT_THROW(PwmProfile({0.1}, {Vector3d::Zero()}), std::invalid_argument);
  EXPECT_THROW(PwmProfile({0.0, 0.0}, {Vector3d::Zero(), Vector3d::Zero()}), std::invalid_argument);
  EXPECT_THROW(PwmProfile({0.0}, {Vector3d(1.5, 0, 0)}), std::invalid_argument);
  EXPECT_THROW(PwmProfile({0.0}, {Vector3d(std::nan(""), 0, 0)}), std::invalid_argument);
}

// --- built-in excitations --------------------------------------------------------------------

TEST(Excitations, NamesRoundTrip) {
  for (const Excitation excitation : {Excitation::kChirp, Excitation::kSteps, Excitation::kZero}) {
    EXPECT_EQ(excitationFromName(doggy::experiments::toString(excitation)), excitation);
  }
  EXPECT_FALSE(excitationFromName("Chirp").has_value());
  EXPECT_FALSE(excitationFromName("moves.csv").has_value());
}

TEST(Excitations, StayWithinTheAmplitude) {
  for (const Excitation excitation : {Excitation::kChirp, Excitation::kSteps, Excitation::kZero}) {
    for (const double amplitude : {0.15, 1.0}) {
      for (int n = 0; n <= 2500; ++n) {
        const Vector3d pwm = excitationPwm(excitation, n * kSampleTime_s, 10.0, amplitude);
        ASSERT_TRUE(pwm.allFinite());
        ASSERT_LE(pwm.cwiseAbs().maxCoeff(), amplitude + 1e-15);
      }
    }
  }
}

TEST(Excitations, ZeroIsZero) {
  for (int n = 0; n <= 250; ++n) {
    EXPECT_EQ(excitationPwm(Excitation::kZero, n * kSampleTime_s, 1.0, 0.5), Vector3d::Zero());
  }
}

TEST(Excitations, ChirpSweepsFromHalfToEightHertzPhaseShifted) {
  constexpr double kDuration_s = 10.0, kAmplitude = 0.15;
  EXPECT_DOUBLE_EQ(doggy::experiments::chirpFrequency_Hz(0.0, kDuration_s), 0.5);
  EXPECT_DOUBLE_EQ(doggy::experiments::chirpFrequency_Hz(kDuration_s, kDuration_s), 8.0);
  // Roll starts at its crest (no drift to one side); yaw and pitch 120° and 240° behind it.
  const Vector3d start = excitationPwm(Excitation::kChirp, 0.0, kDuration_s, kAmplitude);
  EXPECT_NEAR(start[2], kAmplitude, 1e-12);
  EXPECT_NEAR(start[0], -kAmplitude / 2.0, 1e-12);
  EXPECT_NEAR(start[1], -kAmplitude / 2.0, 1e-12);
  // Sign changes count the half cycles: 2 ∫ f dt = 2 f0 T (f1/f0 − 1) / ln(f1/f0) ≈ 54.1.
  int sign_changes = 0;
  double previous = start[2];
  for (int n = 1; n <= 10000; ++n) {
    const double pwm = excitationPwm(Excitation::kChirp, n * 1e-3, kDuration_s, kAmplitude)[2];
    if ((pwm > 0.0) != (previous > 0.0) && pwm != 0.0) ++sign_changes;
    if (pwm != 0.0) previous = pwm;
  }
  EXPECT_NEAR(sign_changes, 54, 2);
  // Faded out at the end.
  EXPECT_LT(excitationPwm(Excitation::kChirp, kDuration_s, kDuration_s, kAmplitude).norm(), 1e-12);
}

TEST(Excitations, StepsAreDoubletsOneJointAtATime) {
  constexpr double a = 0.2;
  const auto at = [](double t, double duration = 10.0) {
    return excitationPwm(Excitation::kSteps, t, duration, a);
  };
  EXPECT_EQ(at(0.1), Vector3d::Zero());    // lead-in rest
  EXPECT_EQ(at(0.3), Vector3d(a, 0, 0));   // yaw +a for 0.25 s
  EXPECT_EQ(at(0.6), Vector3d(-a, 0, 0));  // then −a for 0.25 s
  EXPECT_EQ(at(0.9), Vector3d::Zero());    // then rest
  EXPECT_EQ(at(1.3), Vector3d(0, a, 0));   // pitch
  EXPECT_EQ(at(1.6), Vector3d(0, -a, 0));
  EXPECT_EQ(at(2.3), Vector3d(0, 0, a));  // roll
  EXPECT_EQ(at(2.6), Vector3d(0, 0, -a));
  EXPECT_EQ(at(3.3), Vector3d(a, 0, 0));  // and yaw again
  // A doublet that does not fit into the duration is left out entirely.
  EXPECT_EQ(at(1.3, 1.5), Vector3d::Zero());
  EXPECT_EQ(at(1.3, 1.75), Vector3d(0, a, 0));
}

// --- --input / --duration / --amplitude ------------------------------------------------------

TEST(PwmInputResolve, BuiltInDefaults) {
  const PwmInput input = PwmInput::resolve(PwmInputRequest{}, kSampleTime_s);
  EXPECT_FALSE(input.isProfile());
  EXPECT_EQ(input.excitation(), Excitation::kChirp);
  EXPECT_EQ(input.duration_s(), 10.0);
  EXPECT_EQ(input.amplitude_pwm(), 0.15);
  EXPECT_EQ(input.name(), "chirp");
}

TEST(PwmInputResolve, ProfileFileLastsItsLengthUnlessTold) {
  const TemporaryDirectory directory;
  const std::filesystem::path file =
      directory.write("p.csv", "time_s,pwm_1,pwm_2,pwm_3\n0,0.1,0,0\n0.5,0,0,0\n");
  PwmInputRequest request;
  request.input = file.string();
  const PwmInput input = PwmInput::resolve(request, kSampleTime_s);
  ASSERT_TRUE(input.isProfile());
  EXPECT_DOUBLE_EQ(input.duration_s(), 0.504);
  EXPECT_EQ(input.commandAt(0.2), Vector3d(0.1, 0, 0));
  request.duration_s = 2.0;
  EXPECT_EQ(PwmInput::resolve(request, kSampleTime_s).duration_s(), 2.0);
}

TEST(PwmInputResolve, RejectsBadValuesWithOneLine) {
  const auto message = [](const PwmInputRequest& request) -> std::string {
    try {
      PwmInput::resolve(request, kSampleTime_s);
    } catch (const UsageError& error) {
      return error.what();
    } catch (const PwmProfileError& error) {
      return error.what();
    }
    return "";
  };
  for (const double amplitude : {0.0, -0.1, 1.01, std::numeric_limits<double>::quiet_NaN()}) {
    PwmInputRequest request;
    request.amplitude_pwm = amplitude;
    EXPECT_EQ(message(request).rfind("--amplitude: must be in (0, 1]", 0), 0u) << amplitude;
  }
  for (const double duration : {0.0, -1.0, 3600.5, std::numeric_limits<double>::infinity()}) {
    PwmInputRequest request;
    request.duration_s = duration;
    EXPECT_EQ(message(request).rfind("--duration: must be in (0, 3600] s", 0), 0u) << duration;
  }
  const TemporaryDirectory directory;
  PwmInputRequest with_file;
  with_file.input = directory.write("p.csv", "time_s,pwm_1,pwm_2,pwm_3\n0,0,0,0\n").string();
  with_file.amplitude_pwm = 0.1;
  EXPECT_EQ(message(with_file).rfind("--amplitude: applies to the built-in excitations only", 0),
            0u);
  PwmInputRequest missing;
  missing.input = (directory.path() / "nothing.csv").string();
  EXPECT_EQ(message(missing), "--input: '" + missing.input +
                                  "' is neither a built-in excitation (chirp, steps, zero, calibration) nor an "
                                  "existing pwm profile file");
}

}  // namespace
