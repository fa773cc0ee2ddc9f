#pragma once
// The board layer of the Cortex-M4 build: ARM's MPS2 with the AN386 FPGA image (a Cortex-M4 with
// FPU), as QEMU models it (`qemu-system-arm -machine mps2-an386`). Everything here touches
// registers; the firmware core (firmware.hpp) never does. docs/firmware.md has the memory map.
//
//   UART0       CMSDK APB UART at 0x40004000: the PC link (QEMU: the first -serial)
//   TIMER0      CMSDK APB timer at 0x40000000, clocked by the 25 MHz system clock: the
//               instruction timer
//   TIMER1      CMSDK APB timer at 0x40001000 (IRQ 9): the sample clock of the free-running
//               image (startSampleClock)
//
// The instruction timer. QEMU with `-icount shift=0` advances its virtual clock by exactly
// 2^0 = 1 ns per guest instruction executed, and drives TIMER0 from that clock at 25 MHz: one
// timer tick every 40 ns, i.e. every 40 instructions. So
//
//   instructions = 40 · ticks   (resolution ±40 instructions per measured interval)
//
// calibrateInstructionTimer() checks this against a loop of a known instruction count at boot.
// On hardware the same timer would count cycles / 25 MHz instead; only QEMU makes it an
// instruction counter. Instructions are not cycles: a Cortex-M4 needs at least one cycle per
// instruction, more for loads, taken branches and divisions.

#include <cstddef>
#include <cstdint>

namespace doggy::fw::board {

/// Timer ticks per guest instruction with `-icount shift=0` (see above).
inline constexpr std::uint32_t kInstructionsPerTimerTick = 40;

/// Enables UART0 (8N1, 115200 baud on the real board; QEMU ignores the rate) and starts TIMER0
/// free-running. Call once, first thing in main().
void init();

// --- UART0, polled ------------------------------------------------------------------------------

/// The received byte, if one is waiting (never blocks).
bool uartRead(std::uint8_t& byte);
/// Sleeps (WFI) until a received byte is waiting. A busy-polling wait would keep a host core at
/// 100 % for QEMU while the PC computes (on a 2-core machine, half of what the solver has);
/// halted in WFI, QEMU uses 2 % of a core while it waits. On the robot it saves power.
void uartWaitForInput();
/// Receives into `buffer` up to and including the next 0x00 (a frame's delimiter), or until
/// `capacity` bytes came (a frame longer than any decoder accepts: the caller pushes it on in
/// pieces and the decoder rejects it as too long); sleeps while nothing arrives. Returns the
/// bytes received. Frames handed over whole cost one timed receive call each (one ±1-tick
/// reading error per frame, not per byte).
std::size_t uartReceiveUpToDelimiter(std::uint8_t* buffer, std::size_t capacity);
/// Sends `size` bytes, waiting while the transmit holding register is full.
void uartWrite(const std::uint8_t* data, std::size_t size);
/// Bytes lost because a new byte arrived before the previous one was read (receiver overruns).
std::uint32_t uartRxOverruns();

// --- the sample clock (free-running image) -------------------------------------------------------

/// Starts TIMER1 ticking every `period_ticks` system-clock ticks (25 MHz: 100 000 = 4 ms) and lets
/// its interrupt wake the core from WFI (waitForEvent). Without -icount QEMU's clock is the host's.
void startSampleClock(std::uint32_t period_ticks);
/// Whether a sample tick came since the last call (and consumes it). Ticks that came while the
/// previous sample ran are not queued: a late sample is one sample, as on the robot's timer.
bool takeSampleTick();
/// Sleeps (WFI) until a received byte or a sample tick is pending; returns at once if one is.
void waitForEvent();

// --- the instruction timer ----------------------------------------------------------------------

/// The free-running TIMER0 value (it counts down, wrapping at 2^32 ticks = 172 s of virtual time).
std::uint32_t timerNow();
/// Ticks from `earlier` to `later` (two timerNow() values, less than 2^32 ticks apart).
inline std::uint32_t ticksBetween(std::uint32_t earlier, std::uint32_t later) { return earlier - later; }

/// The boot-time check of instructions = kInstructionsPerTimerTick · ticks: two runs of a loop of
/// exactly 2·n + 1 instructions (doggyCalibrationLoop), timed. Their difference cancels the
/// constant cost of the call and the timer reads.
struct TimerCalibration {
  std::uint32_t short_iterations = 0;
  std::uint32_t long_iterations = 0;
  std::uint32_t short_ticks = 0;
  std::uint32_t long_ticks = 0;
  /// |kInstructionsPerTimerTick · (long_ticks − short_ticks) − 2 (long − short)| ≤ 2 ticks: the
  /// timer counts instructions at the assumed rate (false e.g. without -icount, or another shift).
  bool valid = false;
};
TimerCalibration calibrateInstructionTimer();

/// An identifier for this boot: a counter in RAM that is not initialised at reset, hashed. It
/// differs after a warm reset (the counter survives it) and is arbitrary after power-up; QEMU
/// zeroes RAM, so under QEMU every run has the same boot id.
std::uint32_t bootId();

}  // namespace doggy::fw::board

extern "C" {
/// Runs exactly 2·iterations + 1 instructions for iterations ≥ 1 (startup.S: subs, bne, bx).
void doggyCalibrationLoop(std::uint32_t iterations);
}
