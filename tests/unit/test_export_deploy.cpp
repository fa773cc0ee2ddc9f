// `doggy export` and `doggy deploy` (the firmware issue's export and deploy): the policy file
// round trip, and deploy against a pseudo-terminal pair with the firmware core on its far end
// keeping its own 250 Hz clock, as a microcontroller on a USB–UART adapter would.
#include <gtest/gtest.h>

#include <fcntl.h>
#include <pty.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include <nlohmann/json.hpp>

#include "doggy/fw/firmware.hpp"
#include "policy_frames.hpp"
#include "support/cli_fixture.hpp"

namespace {

using doggy::test::readFile;
using doggy::test::runCli;

class ExportDeploy : public doggy::test::TempFolderTest {
 protected:
  ExportDeploy() : TempFolderTest("doggy-export") {}
};

TEST_F(ExportDeploy, ExportWritesAPolicyFileThatReadsBack) {
  const auto out = path("export");
  const auto r = runCli({"export", "--out", out.string()});
  ASSERT_EQ(r.status, 0) << r.err;
  const doggy::experiments::PolicyFrames frames = doggy::experiments::readPolicyFrames(out / "policy.frames");
  EXPECT_EQ(frames.steps(), 250);  // the shipped horizon, 1 s
  EXPECT_EQ(frames.gains.size(), 25U);
  EXPECT_GT(frames.config.sample_time_s, 0.0F);
  const auto summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "converged");
  EXPECT_EQ(summary["steps"], 250);
  EXPECT_LT(summary["predicted_position_error_m"].get<double>(), 1e-3);
  // policy.csv: one row per step, the float32 numbers the firmware plays.
  EXPECT_EQ(doggy::test::splitLines(readFile(out / "policy.csv")).size(), 251U);

  const auto header = path("header");
  ASSERT_EQ(runCli({"export", "--format", "header", "--out", header.string()}).status, 0);
  EXPECT_NE(readFile(header / "doggy_gains.h").find("doggy_gains[250]"), std::string::npos);
  EXPECT_NE(readFile(header / "doggy_config.h").find("compiledInConfig()"), std::string::npos);
}

// The firmware plays the whole exported policy, so the policy guard holds every step to its tight
// bounds: the thesis TLOC's four iterations on a hit at 5 m/s plan the pitch 0.935 rad past its
// limit, and that policy is not exported (exit 1, the summary says why, no policy file).
TEST_F(ExportDeploy, ThePolicyGuardKeepsAPolicyThatLeavesTheJointRangeFromTheFirmware) {
  const auto out = path("export");
  const auto r = runCli({"export", "--solver", "tloc", "--v-d", "5,5,0", "--out", out.string()});
  EXPECT_EQ(r.status, 1) << r.err;
  EXPECT_NE(r.err.find("the policy guard refused tloc's policy: its played prediction leaves the joint range by"),
            std::string::npos)
      << r.err;
  const auto summary = nlohmann::json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(summary["status"], "policy refused");
  EXPECT_EQ(summary["policy_guard"]["verdict"], "played joint range");
  EXPECT_GT(summary["policy_guard"]["joint_excess_rad"].get<double>(), 0.1);
  EXPECT_FALSE(std::filesystem::exists(out / "policy.frames"));
  EXPECT_FALSE(std::filesystem::exists(out / "policy.csv"));
}

TEST_F(ExportDeploy, ADamagedPolicyFileIsRefusedWithItsOffset) {
  const auto out = path("export");
  ASSERT_EQ(runCli({"export", "--out", out.string()}).status, 0);
  std::string bytes = readFile(out / "policy.frames");
  bytes[bytes.size() / 2] = static_cast<char>(bytes[bytes.size() / 2] ^ 0x01);
  const auto damaged = writeFile("damaged.frames", bytes);
  EXPECT_THROW(doggy::experiments::readPolicyFrames(damaged), doggy::experiments::PolicyFileError);
  const auto truncated = writeFile("truncated.frames", readFile(out / "policy.frames").substr(0, 3000));
  EXPECT_THROW(doggy::experiments::readPolicyFrames(truncated), doggy::experiments::PolicyFileError);
  const auto r = runCli({"deploy", "--port", "/dev/null", "--policy", damaged.string(), "--out", path("d").string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("damaged.frames: the frame at byte"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(path("d")));
}

TEST_F(ExportDeploy, DeployRefusesAMissingDevice) {
  const auto out = path("export");
  ASSERT_EQ(runCli({"export", "--out", out.string()}).status, 0);
  const auto r = runCli({"deploy", "--port", path("no-such-tty").string(), "--policy", (out / "policy.frames").string(),
                         "--out", path("d").string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("cannot open"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(path("d")));
}

TEST_F(ExportDeploy, PilRefusesAMissingImageBeforeRunning) {
  const auto r = runCli({"pil", "--image", path("no-such.elf").string(), "--out", path("pil").string()});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("doggy pil: the firmware image"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("cmake --preset m4"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(path("pil")));
}

// Issue 15 §4: `doggy pil --image /bin/true` ended in "internal error" and 26 lines of QEMU's
// register dump; an image that is not an ARM ELF of this firmware is refused before QEMU starts.
TEST_F(ExportDeploy, PilRefusesAnImageThatIsNotThisFirmware) {
  const auto text = writeFile("notes.elf", "not an image\n");
  std::string x86 = std::string("\x7f" "ELF\x02\x01\x01", 7) + std::string(57, '\0');
  const auto x86_64 = writeFile("x86.elf", x86);
  std::string arm(64, '\0');
  arm.replace(0, 7, std::string("\x7f" "ELF\x01\x01\x01", 7));
  arm[16] = 2;   // e_type: executable
  arm[18] = 40;  // e_machine: ARM
  const auto foreign_arm = writeFile("foreign.elf", arm);
  const std::pair<std::filesystem::path, std::string> cases[] = {
      {text, "is not an ELF file"},
      {x86_64, "is not a 32-bit little-endian ELF file"},
      {foreign_arm, "is an ARM executable without this project's firmware"},
  };
  for (const auto& [image, problem] : cases) {
    const auto r = runCli({"pil", "--image", image.string(), "--out", path("pil").string()});
    EXPECT_EQ(r.status, 2) << image;
    EXPECT_EQ(doggy::test::splitLines(r.err).size(), 1U) << r.err;
    EXPECT_NE(r.err.find("doggy pil: --image: " + image.string() + " " + problem), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(path("pil")));
  }
}

// The firmware on the far end of a pseudo-terminal, stepping every 4 ms by its own clock.
class FreeRunningFirmware {
 public:
  FreeRunningFirmware() : firmware_(std::make_unique<doggy::fw::Firmware>(0xF1E1DU)) {
    char name[256];
    EXPECT_EQ(::openpty(&master_, &slave_, name, nullptr, nullptr), 0);
    name_ = name;
    ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
    thread_ = std::thread([this] { run(); });
  }
  ~FreeRunningFirmware() {
    stop_ = true;
    thread_.join();
    ::close(master_);
    ::close(slave_);
  }
  const std::string& device() const { return name_; }
  const doggy::fw::Firmware& firmware() const { return *firmware_; }

 private:
  void run() {
    auto next = std::chrono::steady_clock::now();
    std::uint8_t buffer[4096];
    while (!stop_) {
      for (;;) {
        const ssize_t n = ::read(master_, buffer, sizeof(buffer));
        if (n <= 0) break;
        firmware_->receive(buffer, static_cast<std::size_t>(n));
      }
      firmware_->step(doggy::fw::SensorSample{});
      const std::size_t out = firmware_->transmit(buffer, sizeof(buffer));
      for (std::size_t done = 0; done < out && !stop_;) {  // a full pty buffer: wait, lose nothing
        const ssize_t n = ::write(master_, buffer + done, out - done);
        if (n > 0) {
          done += static_cast<std::size_t>(n);
        } else {
          std::this_thread::sleep_for(std::chrono::microseconds(200));
        }
      }
      // A microcontroller's clock never bursts to catch up; neither does this one.
      next = std::max(next + std::chrono::milliseconds(4), std::chrono::steady_clock::now());
      std::this_thread::sleep_until(next);
    }
  }

  std::unique_ptr<doggy::fw::Firmware> firmware_;
  int master_ = -1, slave_ = -1;
  std::string name_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST_F(ExportDeploy, DeployPlaysEveryStepOnAFreeRunningFirmware) {
  const auto out = path("export");
  ASSERT_EQ(runCli({"export", "--out", out.string()}).status, 0);
  FreeRunningFirmware device;
  const auto log = path("deploy");
  const auto r = runCli({"deploy", "--port", device.device(), "--policy", (out / "policy.frames").string(), "--out",
                         log.string(), "--baud", "115200"});
  ASSERT_EQ(r.status, 0) << r.err;
  const auto summary = nlohmann::json::parse(readFile(log / "summary.json"));
  EXPECT_EQ(summary["status"], "ok");
  EXPECT_EQ(summary["frames_sent"], 25);
  EXPECT_EQ(summary["samples_in_schedule"], 250);
  EXPECT_EQ(summary["samples_in_fallback"], 0);
  // The firmware took every step in time (none stale) and held the rest pose afterwards.
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const doggy::fw::FirmwareCounters c = device.firmware().counters();
  EXPECT_TRUE(device.firmware().configured());
  EXPECT_EQ(c.gain_steps_accepted, 250U);
  EXPECT_EQ(c.gain_steps_stale, 0U);
  EXPECT_EQ(device.firmware().mode(), doggy::fw::Mode::kFallback);
  EXPECT_EQ(device.firmware().fallbackReason(), doggy::fw::FallbackReason::kRequested);
}

}  // namespace
