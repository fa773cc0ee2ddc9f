// The board's main loop for processor in the loop (target doggy_fw_mps2_an386): the firmware
// core on the Cortex-M4 under QEMU, the plant on the PC. The PC sends CONFIG, GAINS, MODE and one
// SENSORS frame per 4 ms sample; each SENSORS frame makes one Firmware::step, whose STATE and
// ACTUATION frames go back. Sample time is the PC's: the board steps when the sensors arrive.
//
// What a sample costs — the figure in ACTUATION.step_instructions — is every instruction the
// firmware core executes for that sample:
//   * Firmware::receive over every byte that arrived since the previous sample's step: this
//     sample's SENSORS frame and whatever came with it (a GAINS frame at 50 Hz, MODE, HEARTBEAT),
//     so a sample with a GAINS frame counts its decoding;
//   * Firmware::step: Kalman filter, gain schedule or fallback law, current limit and clamp,
//     brake duty, queueing the STATE and ACTUATION frames;
//   * Firmware::transmit copying those frames out.
// Built with DOGGY_COMPILED_IN_POLICY (target doggy_fw_hardcoded, the `doggy export --format
// header` files on the include path), it is the thesis' hard-coded-gain experiment (§5.5.4): the
// robot model and a whole policy are in the image, the PC sends only MODE and, in the loop,
// SENSORS, and the firmware plays the policy from flash, then its position controller.
//
// Not counted: the UART driver moving bytes between its data register and RAM (on the robot a
// DMA channel's work), the idle polling while nothing arrives, and this loop's bookkeeping.
// ACTUATION is queued inside step(), before the sample's transmit, so it carries the cost of the
// previous sample (Firmware::reportStepInstructions); 0 means unknown: the instruction timer
// failed its boot calibration (QEMU run without `-icount shift=0`).
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include "board.hpp"
#include "doggy/fw/firmware.hpp"
#include "doggy/fw/link_frame.hpp"

#ifdef DOGGY_COMPILED_IN_POLICY
#include "doggy_config.h"  // compiledInConfig(): the robot model
#include "doggy_gains.h"   // doggy_gains[doggy_gains_steps]: the policy
#endif

namespace {

namespace fw = doggy::fw;
namespace board = doggy::fw::board;

// A function-local static with a destructor would be registered with __cxa_atexit, whose
// newlib implementation may allocate; the firmware never ends, so it needs none.
static_assert(std::is_trivially_destructible_v<fw::Firmware>, "the firmware object is never destroyed");

constexpr std::size_t kMaxWire = fw::maxEncodedFrameSize(fw::Firmware::kMaxPayload);
std::uint8_t rx[kMaxWire];
std::uint8_t tx[fw::Firmware::kTxCapacity];

// Hands everything the firmware queued to the UART; returns the ticks spent in transmit().
std::uint32_t drainTransmit(fw::Firmware& firmware) {
  std::uint32_t ticks = 0;
  while (true) {
    const std::uint32_t start = board::timerNow();
    const std::size_t n = firmware.transmit(tx, sizeof(tx));
    ticks += board::ticksBetween(start, board::timerNow());
    if (n == 0) return ticks;
    board::uartWrite(tx, n);
  }
}

}  // namespace

int main() {
  board::init();
  const bool timer_valid = board::calibrateInstructionTimer().valid;
#ifdef DOGGY_COMPILED_IN_POLICY
  static const fw::FirmwareConfig config = compiledInConfig();
  static fw::Firmware firmware(board::bootId(), &config);
  // doggy export writes finite steps only; were one not, the image would refuse the schedule and
  // fall back at once when asked to play it.
  static_cast<void>(firmware.setCompiledInSchedule(doggy_gains, doggy_gains_steps));
#else
  // The robot model arrives in a CONFIG frame: processor in the loop runs the model the PC has.
  static fw::Firmware firmware(board::bootId());
#endif
  firmware.setActuationReports(true);

  std::uint32_t sample_ticks = 0;  // the current sample's cost so far
  while (true) {
    const std::size_t size = board::uartReceiveUpToDelimiter(rx, sizeof(rx));
    const std::uint32_t receive_start = board::timerNow();
    firmware.receive(rx, size);
    sample_ticks += board::ticksBetween(receive_start, board::timerNow());

    fw::SensorSample sensors;
    if (firmware.takeSensors(sensors)) {
      const std::uint32_t step_start = board::timerNow();
      firmware.step(sensors);
      sample_ticks += board::ticksBetween(step_start, board::timerNow());
      sample_ticks += drainTransmit(firmware);
      firmware.reportStepInstructions(timer_valid ? board::kInstructionsPerTimerTick * sample_ticks : 0U);
      sample_ticks = 0;
    } else {
      // Whatever the firmware queued outside a step goes out at once, counted in the next sample.
      sample_ticks += drainTransmit(firmware);
    }
  }
}
