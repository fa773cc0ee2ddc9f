// Processor in the loop against software in the loop (the firmware issue): the same batting run
// with the firmware core in this process and with the Cortex-M4 image in QEMU gives the same hit
// to float tolerance — the two differ only in the processor's float rounding. Label m4: skips
// without QEMU or the image, fails instead with DOGGY_REQUIRE_M4=1 (scripts/test.sh).
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>

#include <nlohmann/json.hpp>

#include "closed_loop.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "qemu_link.hpp"
#include "support/cli_fixture.hpp"
#include "support/test_parameters.hpp"
#include "support/thesis_task.hpp"

namespace {

using doggy::experiments::ClosedLoopSettings;
using doggy::experiments::FirmwareLoop;

bool required() {
  const char* value = std::getenv("DOGGY_REQUIRE_M4");
  return value != nullptr && std::string(value) == "1";
}

// Empty when QEMU and `image` are there, else what is missing.
std::string missingFor(const std::filesystem::path& image) {
  if (doggy::experiments::findQemu().empty()) return "qemu-system-arm missing";
  if (!std::filesystem::exists(image)) return image.string() + " missing (cmake --preset m4 && cmake --build --preset m4)";
  return "";
}

TEST(ProcessorInTheLoop, HitsAsSoftwareInTheLoopDoes) {
  const std::filesystem::path image = doggy::experiments::m4FirmwareImage("doggy_fw_mps2_an386");
  if (const std::string missing = missingFor(image); !missing.empty()) {
    if (required()) FAIL() << missing << " (DOGGY_REQUIRE_M4=1)";
    GTEST_SKIP() << missing;
  }
  const auto& parameters = doggy::test::shippedParameters();
  const doggy::problems::BattingConfig config = doggy::test::configWithHorizon(0.5);
  doggy::problems::HitTask task = doggy::test::thesisTask();
  task.hit_time_s = 0.3;  // a short run: QEMU's UART makes processor in the loop ~10× slower than real time
  ClosedLoopSettings settings;
  settings.duration_s = 0.32;
  settings.plant.bearing = true;
  settings.plant.sensor_noise = true;

  settings.firmware = FirmwareLoop::kSil;
  const auto sil = doggy::experiments::runClosedLoop(parameters, config, task, settings);
  settings.firmware = FirmwareLoop::kPil;
  settings.firmware_transport = [image] {
    doggy::experiments::QemuLinkOptions options;
    options.image = image;
    return std::make_unique<doggy::experiments::QemuLink>(options);
  };
  const auto pil = doggy::experiments::runClosedLoop(parameters, config, task, settings);

  ASSERT_TRUE(sil.ok()) << sil.message();
  ASSERT_TRUE(pil.ok()) << pil.message();
  ASSERT_TRUE(sil.position_error_m && pil.position_error_m);
  EXPECT_LT((*sil.position_error_m - *pil.position_error_m).norm(), 1e-6);
  EXPECT_LT((*sil.velocity_error_mps - *pil.velocity_error_mps).norm(), 1e-5);
  EXPECT_LT(sil.position_error_m->norm(), 1e-2);
  ASSERT_TRUE(sil.firmware && pil.firmware);
  EXPECT_EQ(pil.firmware->counters.fallbacks, 0U);
  EXPECT_EQ(pil.firmware->counters.gain_steps_accepted, sil.firmware->counters.gain_steps_accepted);
  // Only the board counts instructions; SIL reports none.
  EXPECT_GT(pil.firmware->max_instructions_per_step, 0U);
  EXPECT_EQ(sil.firmware->max_instructions_per_step, 0U);
  std::printf("hit error SIL %.9f m, PIL %.9f m; PIL instructions per step: median %.0f, max %u\n",
              sil.position_error_m->norm(), pil.position_error_m->norm(), pil.firmware->median_instructions_per_step,
              pil.firmware->max_instructions_per_step);
}

// The thesis' hard-coded-gain experiment (§5.5.4): doggy_fw_hardcoded is app/main.cpp with the
// `doggy export --format header --solver tloc-ls` files (every other option at its default)
// compiled in — scripts/test.sh builds it. Played in QEMU it hits as the same policy compiled
// into the in-process core does; the PC sends no gains; and an image holding another policy
// (here: the PC solving with tloc) is reported as a policy mismatch, not run as if it were right.
class HardCodedGains : public doggy::test::TempFolderTest {
 protected:
  HardCodedGains() : TempFolderTest("doggy-hardcoded") {}
};

TEST_F(HardCodedGains, PlayInQemuAsInTheCoreAndAWrongImageIsReported) {
  const std::filesystem::path image = doggy::experiments::m4FirmwareImage("doggy_fw_hardcoded");
  if (const std::string missing = missingFor(image); !missing.empty()) {
    if (required()) FAIL() << missing << " (scripts/test.sh builds it; DOGGY_REQUIRE_M4=1)";
    GTEST_SKIP() << missing;
  }
  const std::vector<std::string> task = {"--mode", "open-loop", "--gains", "compiled-in"};
  const auto run = [&](std::vector<std::string> arguments, const std::string& solver, const std::string& out) {
    arguments.insert(arguments.end(), task.begin(), task.end());
    arguments.insert(arguments.end(), {"--solver", solver, "--out", path(out).string()});
    return doggy::test::runCli(arguments);
  };
  const auto pil = run({"pil", "--image", image.string()}, "tloc-ls", "pil");
  ASSERT_EQ(pil.status, 0) << pil.err;
  const auto sil = run({"bat", "--firmware", "sil"}, "tloc-ls", "sil");
  ASSERT_EQ(sil.status, 0) << sil.err;

  const nlohmann::json p = nlohmann::json::parse(doggy::test::readFile(path("pil") / "summary.json"));
  const nlohmann::json s = nlohmann::json::parse(doggy::test::readFile(path("sil") / "summary.json"));
  double difference = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    difference = std::max(difference, std::abs(p["position_error_m"][i].get<double>() - s["position_error_m"][i].get<double>()));
  }
  EXPECT_LT(difference, 1e-5);  // the M4's fused multiply-adds over 150 samples of open loop
  EXPECT_LT(p["firmware_report"]["max_policy_mismatch_Nm"].get<double>(), 1e-3);
  EXPECT_EQ(p["firmware_report"]["counters"]["gain_steps_accepted"], 0);  // nothing streamed
  EXPECT_GT(p["firmware_report"]["samples_in_fallback"].get<int>(), 0);   // position control after the motion
  EXPECT_EQ(p["firmware_report"]["counters"]["fallbacks"], 1);
  EXPECT_GT(p["max_instructions_per_step"].get<int>(), 0);
  std::printf("hard-coded gains: |hit error| PIL %.6f m, SIL %.6f m; instructions per step: median %.0f, max %d\n",
              std::hypot(p["position_error_m"][0].get<double>(), p["position_error_m"][1].get<double>(),
                         p["position_error_m"][2].get<double>()),
              std::hypot(s["position_error_m"][0].get<double>(), s["position_error_m"][1].get<double>(),
                         s["position_error_m"][2].get<double>()),
              p["median_instructions_per_step"].get<double>(), p["max_instructions_per_step"].get<int>());

  const auto wrong = run({"pil", "--image", image.string()}, "tloc", "wrong");
  EXPECT_EQ(wrong.status, 1);
  const nlohmann::json w = nlohmann::json::parse(doggy::test::readFile(path("wrong") / "summary.json"));
  EXPECT_EQ(w["status"], "policy mismatch");
}

}  // namespace
