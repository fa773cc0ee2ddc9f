// Processor in the loop against software in the loop (the firmware issue): the same batting run
// with the firmware core in this process and with the Cortex-M4 image in QEMU gives the same hit
// to float tolerance — the two differ only in the processor's float rounding. Label m4: skips
// without QEMU or the image, fails instead with DOGGY_REQUIRE_M4=1 (scripts/test.sh).
#include <gtest/gtest.h>

#include <cstdlib>
#include <memory>

#include "closed_loop.hpp"
#include "doggy/problems/batting_problem.hpp"
#include "qemu_link.hpp"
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

}  // namespace
