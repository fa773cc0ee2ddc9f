// Processor in the loop, end to end: the Cortex-M4 images of the m4 preset in QEMU (mps2-an386)
// through QemuLink (experiments/firmware_link/qemu_link.hpp).
//   - the link self-test image (doggy_fw_link_echo): the instruction timer's boot calibration,
//     frames of every size echoed intact, a corrupted frame rejected and the stream resynchronised,
//     the cost of decoding a 10-step GAINS frame, round-trip throughput;
//   - the firmware image (doggy_fw_mps2_an386) driven by FirmwareSession: configured, fed gains
//     and sensors, it plays the schedule and reports what each sample costs;
//   - QemuLink's errors and its clean shutdown.
// The QEMU tests skip when qemu-system-arm or the images are missing (build them with
// `cmake --preset m4 && cmake --build --preset m4`); scripts/test.sh builds them and sets
// DOGGY_REQUIRE_M4=1, which turns a skip into a failure.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "firmware_session.hpp"
#include "link_echo_report.hpp"
#include "qemu_link.hpp"
#include "support/cli_fixture.hpp"
#include "support/test_parameters.hpp"

namespace {

namespace fs = std::filesystem;
namespace fw = doggy::fw;
namespace echo = doggy::fw::link_echo;
using doggy::experiments::QemuLink;
using doggy::experiments::QemuLinkError;
using doggy::experiments::QemuLinkOptions;
using Bytes = std::vector<std::uint8_t>;
using Clock = std::chrono::steady_clock;
using std::chrono::milliseconds;

constexpr std::size_t kMaxPayload = echo::kMaxPayload;
constexpr milliseconds kReplyTimeout{10000};  // generous: a loaded 2-core CI machine
constexpr std::uint32_t kHostBootId = 0x00C0FFEEU;

// Why the QEMU tests cannot run here, or empty.
std::string missingForQemu(const fs::path& image) {
  if (doggy::experiments::findQemu().empty()) return "qemu-system-arm is not installed (Debian package qemu-system-arm)";
  if (!fs::is_regular_file(image)) {
    return image.string() + " is missing: build it with `cmake --preset m4 && cmake --build --preset m4`";
  }
  return {};
}

bool qemuRequired() {
  const char* value = std::getenv("DOGGY_REQUIRE_M4");
  return value != nullptr && std::string(value) == "1";
}

Bytes encode(fw::MessageType type, std::uint16_t sequence, const Bytes& payload) {
  Bytes frame(fw::maxEncodedFrameSize(kMaxPayload));
  const fw::FrameHeader header{type, sequence, kHostBootId};
  const std::size_t n = fw::encodeFrame<kMaxPayload>(header, payload.data(), payload.size(), frame.data(), frame.size());
  frame.resize(n);
  return frame;
}

struct Frame {
  fw::FrameHeader header;
  Bytes payload;
};

// The board's frames, one at a time, from the bytes QemuLink reads.
class FrameReader {
 public:
  explicit FrameReader(QemuLink& link) : link_(&link) {}

  // The next accepted frame; nullopt if none completes within `timeout`. Rejected frames count.
  std::optional<Frame> next(milliseconds timeout = kReplyTimeout) {
    const auto deadline = Clock::now() + timeout;
    while (true) {
      while (offset_ < bytes_.size()) {
        const auto result = decoder_->push(bytes_[offset_++]);
        if (result == Decoder::Result::kRejected) ++rejected_;
        if (result != Decoder::Result::kFrame) continue;
        const std::uint8_t* p = decoder_->payload();
        return Frame{decoder_->header(), Bytes(p, p + decoder_->payloadSize())};
      }
      bytes_.clear();
      offset_ = 0;
      const auto left = std::chrono::duration_cast<milliseconds>(deadline - Clock::now());
      if (left.count() <= 0 || !link_->read(bytes_, left)) return std::nullopt;
    }
  }

  // The next frame, which must be a report of `kind`.
  Bytes nextReport(echo::ReportKind kind) {
    const std::optional<Frame> frame = next();
    if (!frame) {
      ADD_FAILURE() << "no report within " << kReplyTimeout.count() << " ms; QEMU said: " << link_->qemuMessages();
      return {};
    }
    if (!echo::isReport(frame->payload.data(), frame->payload.size(), kind)) {
      ADD_FAILURE() << "expected a report of kind " << static_cast<int>(kind) << ", got a frame of type "
                    << static_cast<int>(frame->header.type) << " with " << frame->payload.size() << " bytes";
      return {};
    }
    return frame->payload;
  }

  int rejected() const { return rejected_; }

 private:
  using Decoder = fw::FrameDecoder<kMaxPayload>;
  QemuLink* link_;
  std::unique_ptr<Decoder> decoder_ = std::make_unique<Decoder>();
  Bytes bytes_;
  std::size_t offset_ = 0;
  int rejected_ = 0;
};

Bytes randomPayload(std::mt19937& random, std::size_t size) {
  // A third zeros: COBS must stuff them (runs of zeros and of non-zeros both occur).
  std::uniform_int_distribution<int> byte(0, 255);
  std::bernoulli_distribution zero(1.0 / 3.0);
  Bytes payload(size);
  for (auto& b : payload) b = zero(random) ? 0 : static_cast<std::uint8_t>(byte(random));
  return payload;
}

// --- the link self-test image -------------------------------------------------------------------

class LinkEcho : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string missing = missingForQemu(image());
    if (!missing.empty()) {
      if (qemuRequired()) FAIL() << missing << " (DOGGY_REQUIRE_M4=1)";
      GTEST_SKIP() << missing;
    }
  }

  static fs::path image() { return doggy::experiments::m4FirmwareImage("doggy_fw_link_echo"); }

  // Starts QEMU and reads the boot report.
  echo::BootReport start(int icount_shift = 0) {
    QemuLinkOptions options;
    options.image = image();
    options.icount_shift = icount_shift;
    const auto started = Clock::now();
    link_ = std::make_unique<QemuLink>(options);
    reader_ = std::make_unique<FrameReader>(*link_);
    const Bytes boot = reader_->nextReport(echo::ReportKind::kBoot);
    startup_ms_ = std::chrono::duration<double, std::milli>(Clock::now() - started).count();
    if (boot.empty()) return {};
    return echo::decodeBootReport(boot.data());
  }

  // Sends `payload` in a frame and checks that it comes back intact, followed by its report.
  echo::FrameReport roundTrip(fw::MessageType type, std::uint16_t sequence, const Bytes& payload) {
    const Bytes frame = encode(type, sequence, payload);
    link_->write(frame.data(), frame.size());
    const std::optional<Frame> back = reader_->next();
    if (!back) {
      ADD_FAILURE() << "no echo of a " << payload.size() << "-byte payload; QEMU said: " << link_->qemuMessages();
      return {};
    }
    EXPECT_EQ(back->header.type, type);
    EXPECT_EQ(back->header.sequence, sequence);
    EXPECT_EQ(back->header.boot_id, kHostBootId);
    EXPECT_EQ(back->payload, payload) << "payload of " << payload.size() << " bytes";
    const Bytes report = reader_->nextReport(echo::ReportKind::kFrame);
    if (report.empty()) return {};
    const echo::FrameReport r = echo::decodeFrameReport(report.data());
    EXPECT_EQ(r.error, 0U);
    EXPECT_EQ(r.wire_bytes, frame.size());
    EXPECT_EQ(r.payload_bytes, payload.size());
    return r;
  }

  std::unique_ptr<QemuLink> link_;
  std::unique_ptr<FrameReader> reader_;
  double startup_ms_ = 0.0;
};

TEST_F(LinkEcho, BootCalibrationShowsFortyInstructionsPerTimerTick) {
  const echo::BootReport boot = start();
  std::cout << "QEMU start-up to the boot report: " << startup_ms_ << " ms\n";
  RecordProperty("startup_ms", std::to_string(startup_ms_));
  EXPECT_EQ(boot.instructions_per_tick, 40U);
  EXPECT_EQ(boot.calibration_valid, 1U);
  // The loop runs 2 n + 1 instructions; around it the call and the timer reads add a few. So
  // the short run reads 2 n / 40 ticks plus at most one for the overhead and one for the
  // reading, and the difference of the runs is exact to a tick either way.
  const std::int64_t short_known = 2 * std::int64_t{boot.calibration_short_iterations};
  const std::int64_t short_measured = 40 * std::int64_t{boot.calibration_short_ticks};
  EXPECT_GE(short_measured, short_known - 40);
  EXPECT_LE(short_measured, short_known + 80);
  const std::int64_t delta_known =
      2 * (std::int64_t{boot.calibration_long_iterations} - std::int64_t{boot.calibration_short_iterations});
  const std::int64_t delta_measured =
      40 * (std::int64_t{boot.calibration_long_ticks} - std::int64_t{boot.calibration_short_ticks});
  EXPECT_LE(std::abs(delta_measured - delta_known), 40) << "ticks " << boot.calibration_short_ticks << ", "
                                                        << boot.calibration_long_ticks;
}

TEST_F(LinkEcho, CalibrationFailsWhenVirtualTimeIsNotOneNanosecondPerInstruction) {
  // With -icount shift=1 an instruction takes 2 ns: the timer ticks twice as often per
  // instruction, and the image must notice rather than report wrong counts.
  const echo::BootReport boot = start(1);
  EXPECT_EQ(boot.calibration_valid, 0U);
  const std::int64_t delta_ticks =
      std::int64_t{boot.calibration_long_ticks} - std::int64_t{boot.calibration_short_ticks};
  const std::int64_t delta_instructions =
      2 * (std::int64_t{boot.calibration_long_iterations} - std::int64_t{boot.calibration_short_iterations});
  EXPECT_NEAR(static_cast<double>(delta_ticks), static_cast<double>(delta_instructions) / 20.0, 2.0);
}

TEST_F(LinkEcho, EchoesFramesOfEverySizeIntact) {
  start();
  std::mt19937 random(7);
  std::uint16_t sequence = 1;
  std::uint32_t accepted = 0;
  // Around the COBS block length of 254 and up to the largest payload.
  for (const std::size_t size : std::vector<std::size_t>{0, 1, 2, 253, 254, 255, 507, 508, 509, 1000, 2045, 2048}) {
    const Bytes payload = randomPayload(random, size);
    const echo::FrameReport r = roundTrip(fw::MessageType::kGains, sequence++, payload);
    ++accepted;
    EXPECT_EQ(r.frames_accepted, accepted);
    EXPECT_EQ(r.frames_rejected, 0U);
    EXPECT_GT(r.decode_instructions, 0U);
    EXPECT_GT(r.encode_instructions, 0U);
  }
  // A payload without any zero byte (COBS blocks of the full 254) and one of zeros only.
  roundTrip(fw::MessageType::kState, sequence++, Bytes(2048, 0xA5));
  roundTrip(fw::MessageType::kState, sequence++, Bytes(2048, 0x00));
  EXPECT_EQ(reader_->rejected(), 0);
}

TEST_F(LinkEcho, RejectsACorruptedFrameAndResynchronises) {
  start();
  std::mt19937 random(11);
  const Bytes payload = randomPayload(random, 300);
  Bytes frame = encode(fw::MessageType::kGains, 1, payload);
  frame[100] = static_cast<std::uint8_t>(frame[100] ^ 0x10U);  // one flipped bit
  if (frame[100] == 0x00) frame[100] = 0x01;                     // stay one frame
  link_->write(frame.data(), frame.size());
  const Bytes report = reader_->nextReport(echo::ReportKind::kFrame);
  ASSERT_FALSE(report.empty());
  const echo::FrameReport r = echo::decodeFrameReport(report.data());
  EXPECT_TRUE(r.error == static_cast<std::uint32_t>(fw::FrameError::kCrc) ||
              r.error == static_cast<std::uint32_t>(fw::FrameError::kCobs))
      << "error " << r.error;
  EXPECT_EQ(r.frames_accepted, 0U);
  EXPECT_EQ(r.frames_rejected, 1U);
  // The next intact frame gets through.
  const echo::FrameReport next = roundTrip(fw::MessageType::kGains, 2, payload);
  EXPECT_EQ(next.frames_accepted, 1U);
}

TEST_F(LinkEcho, MeasuresTheCostOfDecodingATenStepGainsFrame) {
  start();
  // A full GAINS message (10 steps: 2045 bytes of payload) with gains of a realistic spread.
  std::mt19937 random(3);
  std::normal_distribution<float> value(0.0F, 5.0F);
  fw::GainsMessage gains;
  gains.first_sample = 1000;
  gains.count = fw::kMaxGainStepsPerFrame;
  for (auto& step : gains.steps) {
    for (auto& u : step.u_ff_Nm) u = value(random);
    for (auto& row : step.gain) {
      for (auto& k : row) k = value(random);
    }
    for (auto& x : step.x_ref) x = value(random) * 0.1F;
  }
  Bytes payload(fw::kGainsMaxPayloadSize);
  ASSERT_EQ(fw::encodePayload(gains, payload.data(), payload.size()), 2045U);

  const echo::FrameReport r = roundTrip(fw::MessageType::kGains, 1, payload);
  const double per_byte = static_cast<double>(r.decode_instructions) / r.wire_bytes;
  std::cout << "10-step GAINS frame: " << r.wire_bytes << " bytes on the wire, decoded in " << r.decode_instructions
            << " instructions (" << per_byte << " per byte), re-encoded in " << r.encode_instructions
            << " instructions (" << static_cast<double>(r.encode_instructions) / r.wire_bytes << " per byte)\n";
  RecordProperty("gains_decode_instructions", std::to_string(r.decode_instructions));
  RecordProperty("gains_encode_instructions", std::to_string(r.encode_instructions));
  // The decoder must at least store, COBS-decode and CRC each byte (a few instructions each);
  // far more than 100 per byte would be a codec gone wrong (it measures 10–20).
  EXPECT_GT(per_byte, 3.0);
  EXPECT_LT(per_byte, 100.0);
}

TEST_F(LinkEcho, RoundTripThroughput) {
  start();
  std::mt19937 random(5);
  const Bytes payload = randomPayload(random, 2045);
  const Bytes frame = encode(fw::MessageType::kGains, 1, payload);
  constexpr int kFrames = 30;
  const auto started = Clock::now();
  for (int i = 0; i < kFrames; ++i) {
    const Bytes f = encode(fw::MessageType::kGains, static_cast<std::uint16_t>(i + 1), payload);
    link_->write(f.data(), f.size());
    const std::optional<Frame> back = reader_->next();
    ASSERT_TRUE(back.has_value()) << "frame " << i << "; QEMU said: " << link_->qemuMessages();
    ASSERT_EQ(back->payload, payload);
    ASSERT_FALSE(reader_->nextReport(echo::ReportKind::kFrame).empty());
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - started).count();
  const double bytes = static_cast<double>(kFrames) * static_cast<double>(frame.size());
  std::cout << "round trips of " << frame.size() << "-byte frames: " << kFrames / seconds << " frames/s, "
            << bytes / seconds / 1000.0 << " kB/s each way\n";
  RecordProperty("round_trip_kB_per_s", std::to_string(bytes / seconds / 1000.0));
}

TEST_F(LinkEcho, ShutdownLeavesNoProcess) {
  start();
  const pid_t pid = link_->pid();
  ASSERT_GT(pid, 0);
  EXPECT_EQ(::kill(pid, 0), 0);
  link_.reset();  // the destructor stops and reaps QEMU
  errno = 0;
  EXPECT_EQ(::kill(pid, 0), -1);
  EXPECT_EQ(errno, ESRCH);  // neither running nor a zombie waiting to be reaped
}

TEST_F(LinkEcho, ReportsWhatQemuSaysWhenItExits) {
  QemuLinkOptions options;
  options.image = image();
  options.icount_shift = 99;  // QEMU refuses this
  QemuLink link(options);
  Bytes out;
  try {
    link.read(out, kReplyTimeout);
    FAIL() << "read() returned although QEMU refused its command line";
  } catch (const QemuLinkError& e) {
    EXPECT_NE(std::string(e.what()).find("shift"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(link.running());
}

// --- the firmware image -------------------------------------------------------------------------

class FirmwareImage : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string missing = missingForQemu(image());
    if (!missing.empty()) {
      if (qemuRequired()) FAIL() << missing << " (DOGGY_REQUIRE_M4=1)";
      GTEST_SKIP() << missing;
    }
  }
  static fs::path image() { return doggy::experiments::m4FirmwareImage("doggy_fw_mps2_an386"); }
};

// The schedule that holds the robot at rest: the fallback's LQR gain as a gain schedule
// (u = u_ff + K (x − x_ref) with K = −K_fb, x_ref = the rest state).
fw::GainsMessage holdingGains(const fw::FirmwareConfig& config, std::uint32_t first_sample) {
  fw::GainsMessage gains;
  gains.first_sample = first_sample;
  gains.count = fw::kMaxGainStepsPerFrame;
  for (auto& step : gains.steps) {
    for (int i = 0; i < fw::kJoints; ++i) {
      step.u_ff_Nm[i] = 0.0F;
      for (int j = 0; j < fw::kControlStates; ++j) step.gain[i][j] = -config.fallback_gain[i][j];
    }
    for (int j = 0; j < fw::kControlStates; ++j) step.x_ref[j] = config.rest_state[j];
  }
  return gains;
}

TEST_F(FirmwareImage, RunsTheScheduleAndReportsWhatEverySampleCosts) {
  QemuLinkOptions options;
  options.image = image();
  QemuLink link(options);
  doggy::experiments::FirmwareSession session(link, kHostBootId, kReplyTimeout);
  const fw::FirmwareConfig config = doggy::solvers::firmwareConfig(doggy::test::shippedParameters());
  session.configure(config);

  // Pseudo Code 1's rhythm: every N_up = 5 samples a GAINS frame with the next 2·N_up steps,
  // then the sample's SENSORS. The robot rests: zero encoder counts and rates.
  constexpr std::uint32_t kSamples = 60;
  const doggy::robot::SensorReadings at_rest;
  std::vector<std::uint32_t> cost(kSamples, 0);  // cost[k]: sample k, from ACTUATION of k + 1
  const auto started = Clock::now();
  for (std::uint32_t k = 0; k <= kSamples; ++k) {
    if (k % fw::kSamplesPerUpdate == 0) session.sendGains(holdingGains(config, k));
    if (k == 0) session.setMode(fw::Mode::kSchedule);
    const doggy::experiments::FirmwareExchange answer = session.exchange(k, at_rest);
    EXPECT_EQ(answer.state.mode, fw::Mode::kSchedule) << "sample " << k;
    if (k > 0) cost[k - 1] = answer.actuation.step_instructions;
  }
  const double seconds = std::chrono::duration<double>(Clock::now() - started).count();

  // Sample 0 also decodes CONFIG and MODE; from sample 1 on every fifth decodes a GAINS frame.
  std::uint32_t with_gains_min = UINT32_MAX, with_gains_max = 0, without_min = UINT32_MAX, without_max = 0;
  for (std::uint32_t k = 1; k < kSamples; ++k) {
    ASSERT_GT(cost[k], 0U) << "sample " << k << ": the board's instruction timer failed its calibration";
    if (k % fw::kSamplesPerUpdate == 0) {
      with_gains_min = std::min(with_gains_min, cost[k]);
      with_gains_max = std::max(with_gains_max, cost[k]);
    } else {
      without_min = std::min(without_min, cost[k]);
      without_max = std::max(without_max, cost[k]);
    }
  }
  std::cout << "instructions per sample (receive + step + transmit): " << without_min << "–" << without_max
            << " without a GAINS frame, " << with_gains_min << "–" << with_gains_max
            << " with one; sample 0 (CONFIG, GAINS, MODE): " << cost[0] << "\n"
            << "processor in the loop ran " << kSamples + 1 << " samples in " << seconds << " s ("
            << (kSamples + 1) / seconds << " samples/s; the robot's loop runs 250)\n";
  RecordProperty("sample_instructions_max", std::to_string(without_max));
  RecordProperty("sample_with_gains_instructions_max", std::to_string(with_gains_max));
  // A GAINS frame is 2 kB to decode: the samples that carry one cost clearly more.
  EXPECT_GT(with_gains_min, without_max);
}

// --- QemuLink's own errors (no QEMU needed) -----------------------------------------------------

// doggy deploy against the firmware in QEMU (the firmware issue's "tested against the QEMU
// firmware"): the free-running image keeps its own sample clock (TIMER1, 4 ms × the m4 build's
// DOGGY_SAMPLE_CLOCK_SLOWDOWN, 20: QEMU's UART model carries ~15 kB/s, the gains need 103 kB/s), its UART
// on a pseudo-terminal; deploy opens that terminal as it would the robot's serial adapter,
// follows the device's STATE clock and streams a 100-step policy just in time. Every step plays
// in schedule mode, none arrives stale, and the device ends in the fallback deploy asks for.
TEST(DeployToQemu, PlaysEveryStepOnTheFreeRunningImage) {
  const fs::path image = doggy::experiments::m4FirmwareImage("doggy_fw_free_running");
  if (const std::string missing = missingForQemu(image); !missing.empty()) {
    if (qemuRequired()) FAIL() << missing << " (DOGGY_REQUIRE_M4=1)";
    GTEST_SKIP() << missing;
  }
  std::string pattern = (fs::temp_directory_path() / "doggy-deploy-qemu-XXXXXX").string();
  ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
  const fs::path dir = pattern;
  // A 0.4 s horizon (100 steps) and t_d = 0.3 s keep the run short: 125 samples of 80 ms.
  std::string config = doggy::test::readFile(doggy::problems::defaultBattingConfigFile());
  const std::size_t at = config.find("horizon_s: 1.0");
  ASSERT_NE(at, std::string::npos);
  config.replace(at, 14, "horizon_s: 0.4");
  std::ofstream(dir / "short.yaml") << config;
  const auto exported = doggy::test::runCli(
      {"export", "--config", (dir / "short.yaml").string(), "--t-d", "0.3", "--out", (dir / "export").string()});
  ASSERT_EQ(exported.status, 0) << exported.err;

  QemuLinkOptions options;
  options.image = image;
  options.uart_on_pty = true;
  QemuLink qemu(options);
  ASSERT_EQ(qemu.ptyDevice().rfind("/dev/", 0), 0U) << qemu.ptyDevice();
  const auto deployed = doggy::test::runCli({"deploy", "--port", qemu.ptyDevice(), "--policy",
                                             (dir / "export" / "policy.frames").string(), "--out",
                                             (dir / "deploy").string()});
  ASSERT_EQ(deployed.status, 0) << deployed.err << "\nQEMU said: " << qemu.qemuMessages();
  const nlohmann::json summary = nlohmann::json::parse(doggy::test::readFile(dir / "deploy" / "summary.json"));
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["steps"], 100);
  EXPECT_EQ(summary["samples_in_schedule"], 100);
  EXPECT_EQ(summary["samples_in_fallback"], 0);
  EXPECT_EQ(summary["counters"]["gain_steps_accepted"], 100);
  EXPECT_EQ(summary["counters"]["gain_steps_stale"], 0);
  EXPECT_EQ(summary["counters"]["messages_rejected"], 0);
  EXPECT_EQ(summary["last_fallback_reason"], static_cast<int>(fw::FallbackReason::kRequested));
  std::error_code ignored;
  fs::remove_all(dir, ignored);
}

TEST(QemuLinkErrors, AMissingImageNamesTheBuildCommand) {
  QemuLinkOptions options;
  options.image = "/nonexistent/doggy_fw_link_echo.elf";
  try {
    QemuLink link(options);
    FAIL() << "started without an image";
  } catch (const QemuLinkError& e) {
    EXPECT_NE(std::string(e.what()).find("cmake --preset m4 && cmake --build --preset m4"), std::string::npos)
        << e.what();
  }
}

TEST(QemuLinkErrors, AMissingQemuNamesTheDebianPackage) {
  const fs::path image = fs::path(::testing::TempDir()) / "doggy_test_qemu_link_image.elf";
  std::ofstream(image) << "not an ELF: QEMU is never started\n";
  QemuLinkOptions options;
  options.image = image;
  options.qemu = "doggy-no-such-qemu-system-arm";
  try {
    QemuLink link(options);
    FAIL() << "started a QEMU that does not exist";
  } catch (const QemuLinkError& e) {
    EXPECT_NE(std::string(e.what()).find("Debian package 'qemu-system-arm'"), std::string::npos) << e.what();
  }
  fs::remove(image);
}

TEST(QemuLinkErrors, TheImageFolderCanBeMovedByTheEnvironment) {
  const char* previous = std::getenv("DOGGY_M4_ELF_DIR");
  const std::string saved = previous != nullptr ? previous : "";
  ::setenv("DOGGY_M4_ELF_DIR", "/somewhere/else", 1);
  EXPECT_EQ(doggy::experiments::m4FirmwareImage("doggy_fw_link_echo"), fs::path("/somewhere/else/doggy_fw_link_echo.elf"));
  ::unsetenv("DOGGY_M4_ELF_DIR");
  EXPECT_EQ(doggy::experiments::m4FirmwareDirectory(), fs::path(DOGGY_M4_ELF_DIR));  // the compiled-in default
  if (previous != nullptr) ::setenv("DOGGY_M4_ELF_DIR", saved.c_str(), 1);
}

}  // namespace
