// The Cortex-M4 benchmark (firmware/app/bench.cpp, image doggy_fw_bench) in QEMU: sends it the
// shipped robot model in a CONFIG frame, reads its report and prints what each part of the
// 250 Hz step costs in instructions (label m4). Run it alone with
//
//   ctest --test-dir <build> -R M4Bench --output-on-failure -V
//
// or the binary itself (test_m4_bench). It skips when QEMU or the image is missing, and fails
// instead with DOGGY_REQUIRE_M4=1, like test_qemu_link.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "bench_report.hpp"
#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "qemu_link.hpp"
#include "support/test_parameters.hpp"

namespace {

namespace fs = std::filesystem;
namespace fw = doggy::fw;
namespace bench = doggy::fw::bench;
using doggy::experiments::QemuLink;
using doggy::experiments::QemuLinkOptions;
using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxPayload = 2048;

TEST(M4Bench, ReportsTheInstructionsOfEveryPartOfTheStep) {
  const fs::path image = doggy::experiments::m4FirmwareImage("doggy_fw_bench");
  std::string missing;
  if (doggy::experiments::findQemu().empty()) missing = "qemu-system-arm is not installed";
  else if (!fs::is_regular_file(image)) missing = image.string() + " is missing: cmake --preset m4 && cmake --build --preset m4";
  if (!missing.empty()) {
    const char* required = std::getenv("DOGGY_REQUIRE_M4");
    if (required != nullptr && std::string(required) == "1") FAIL() << missing << " (DOGGY_REQUIRE_M4=1)";
    GTEST_SKIP() << missing;
  }

  QemuLinkOptions options;
  options.image = image;
  QemuLink link(options);
  const fw::FirmwareConfig config = doggy::solvers::firmwareConfig(doggy::test::shippedParameters());
  std::vector<std::uint8_t> frame(fw::maxEncodedFrameSize(kMaxPayload));
  const std::size_t n = fw::encodeMessageFrame<kMaxPayload>(fw::MessageType::kConfig, 0, 0x00C0FFEEU, config,
                                                            frame.data(), frame.size());
  ASSERT_GT(n, 0U);
  link.write(frame.data(), n);

  auto decoder = std::make_unique<fw::FrameDecoder<kMaxPayload>>();
  bench::Report report;
  bool have_report = false;
  const auto deadline = Clock::now() + std::chrono::seconds(60);
  std::vector<std::uint8_t> bytes;
  while (!have_report && Clock::now() < deadline) {
    bytes.clear();
    if (!link.read(bytes, std::chrono::milliseconds(1000))) continue;
    for (const std::uint8_t b : bytes) {
      if (decoder->push(b) != fw::FrameDecoder<kMaxPayload>::Result::kFrame) continue;
      if (bench::decodeReport(decoder->payload(), decoder->payloadSize(), report)) have_report = true;
    }
  }
  ASSERT_TRUE(have_report) << "no report from the benchmark image; QEMU said: " << link.qemuMessages();
  ASSERT_EQ(report.instructions_per_tick, 40U) << "the instruction timer failed its boot calibration";

  std::printf("Cortex-M4 instructions per part (%u samples; each figure ±40):\n", report.samples);
  std::printf("%-44s %6s %8s %8s %8s\n", "part", "runs", "min", "mean", "max");
  for (std::size_t i = 0; i < bench::kPartCount; ++i) {
    const bench::PartStats& p = report.parts[i];
    const char* name = bench::partName(static_cast<bench::Part>(i));
    if (p.count == 0) {
      std::printf("%-44s %6u\n", name, 0U);
      continue;
    }
    std::printf("%-44s %6u %8u %8u %8u\n", name, p.count, p.min, p.total / p.count, p.max);
    RecordProperty(std::string("max_") + std::to_string(i), std::to_string(p.max));
  }
  std::printf("firmware counters: %u measurement components gated, %u fallbacks, %u gain steps accepted\n",
              report.measurements_gated, report.fallbacks, report.gain_steps_accepted);
  std::printf("robot configuration (frames at %u baud, %u bytes a sample): %u fallbacks, %u gain steps accepted\n",
              bench::kWireBaud, bench::kWireBytesPerSample, report.robot_fallbacks, report.robot_gain_steps_accepted);
  std::printf("Kalman rank-1 update, assembly against the C++ reference: %u of %u floats differ\n",
              report.rank1_mismatched_floats, bench::kRank1Trials * 272U);
  std::fflush(stdout);
  // The assembly rounds as the C++ does: the same operations in the same order.
  EXPECT_EQ(report.rank1_mismatched_floats, 0U);
  // The robot configuration played its schedule throughout: every frame arrived in time (the
  // first one before sample 0, then 8 fresh steps of each of the 49 frames sent while it ran).
  EXPECT_EQ(report.robot_fallbacks, 0U);
  EXPECT_EQ(report.robot_gain_steps_accepted, 10U + 49U * 8U);
  const bench::PartStats& sample = report.parts[static_cast<std::size_t>(bench::Part::kSample)];
  EXPECT_EQ(sample.count, report.samples);
  for (const auto part : {bench::Part::kKalmanPredict, bench::Part::kKalmanUpdate, bench::Part::kReceiveGains,
                          bench::Part::kReceiveGainsZero, bench::Part::kStateEncode,
                          bench::Part::kRobotCompletingDense, bench::Part::kRobotCompletingZero,
                          bench::Part::kRobotCompletingHolding, bench::Part::kRobotBytesDense,
                          bench::Part::kRobotBytesZero, bench::Part::kRobotBytesHolding, bench::Part::kRobotIdle}) {
    EXPECT_GT(report.parts[static_cast<std::size_t>(part)].count, 0U) << bench::partName(part);
  }
}

}  // namespace
