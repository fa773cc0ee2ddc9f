// The free-running image (target doggy_fw_free_running): the firmware as it runs on the robot —
// its own 250 Hz clock (TIMER1), the PC's link on UART0, nothing in lockstep. It is what
// `doggy deploy` talks to (docs/firmware.md, "Deploy to QEMU"):
//
//   bytes on UART0 ──► Firmware::receive, as they arrive (between samples)
//   each sample tick ─► Firmware::step(the board's sensors) ─► STATE out on UART0
//
// The board's sensors: QEMU models no encoders and no IMUs, so this board reads the robot at rest
// (encoder counts 0, gyros 0): the Kalman filter estimates rest, and the gains act on that. On the
// robot, readSensors() would read the encoder counters and the two IMUs.
//
// The sample period is 4 ms × DOGGY_SAMPLE_CLOCK_SLOWDOWN (firmware/hal/mps2_an386/CMakeLists.txt).
// QEMU's model of the CMSDK UART delivers one received byte per turn of its main loop — about
// 15 kB/s, a seventh of the 103 kB/s the gains need at 250 Hz — so under QEMU the image runs its
// clock slower (the m4 build: 20 times; 10 still played every step, 5 did not:
// scripts/qemu-deploy-slowdown.sh), and the PC, which follows the device's STATE clock, slows with
// it. The model (CONFIG) keeps T_s = 4 ms: only wall-clock time stretches. A board with a real
// UART builds it with a slowdown of 1.
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "board.hpp"
#include "doggy/fw/firmware.hpp"

#ifndef DOGGY_SAMPLE_CLOCK_SLOWDOWN
#error "DOGGY_SAMPLE_CLOCK_SLOWDOWN: the sample clock's slowdown (1 on a real board) must be defined"
#endif

namespace {

namespace fw = doggy::fw;
namespace board = doggy::fw::board;

static_assert(std::is_trivially_destructible_v<fw::Firmware>, "the firmware object is never destroyed");
static_assert(DOGGY_SAMPLE_CLOCK_SLOWDOWN >= 1, "the sample clock cannot run faster than 250 Hz");

// 4 ms of the 25 MHz system clock, times the slowdown.
constexpr std::uint32_t kSamplePeriodTicks = 100000U * static_cast<std::uint32_t>(DOGGY_SAMPLE_CLOCK_SLOWDOWN);

std::uint8_t rx[256];
std::uint8_t tx[fw::Firmware::kTxCapacity];

// The robot at rest, as far as this board can tell (see above).
fw::SensorSample readSensors() { return fw::SensorSample{}; }

void drainTransmit(fw::Firmware& firmware) {
  for (std::size_t n = firmware.transmit(tx, sizeof(tx)); n > 0; n = firmware.transmit(tx, sizeof(tx))) {
    board::uartWrite(tx, n);
  }
}

}  // namespace

int main() {
  board::init();
  // The robot model arrives in a CONFIG frame (doggy deploy sends the policy file's).
  static fw::Firmware firmware(board::bootId());
  board::startSampleClock(kSamplePeriodTicks);
  while (true) {
    std::size_t size = 0;
    while (size < sizeof(rx) && board::uartRead(rx[size])) ++size;
    if (size > 0) firmware.receive(rx, size);
    if (board::takeSampleTick()) {
      firmware.step(readSensors());
      drainTransmit(firmware);
    } else if (size == 0) {
      board::waitForEvent();
    }
  }
}
