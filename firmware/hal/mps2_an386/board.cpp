#include "board.hpp"

namespace doggy::fw::board {

namespace {

// Register blocks of the Cortex-M System Design Kit peripherals (ARM DDI 0479, CMSDK TRM).
// Addresses and the system clock are those of the AN386 image (ARM AN386; QEMU hw/arm/mps2.c).
constexpr std::uintptr_t kUart0Base = 0x40004000U;
constexpr std::uintptr_t kTimer0Base = 0x40000000U;
constexpr std::uintptr_t kTimer1Base = 0x40001000U;
constexpr std::uint32_t kSystemClock_Hz = 25000000U;
constexpr std::uint32_t kLinkBaud = 115200U;

volatile std::uint32_t& reg(std::uintptr_t address) { return *reinterpret_cast<volatile std::uint32_t*>(address); }

// CMSDK APB UART
volatile std::uint32_t& uartData() { return reg(kUart0Base + 0x00U); }
volatile std::uint32_t& uartState() { return reg(kUart0Base + 0x04U); }
volatile std::uint32_t& uartCtrl() { return reg(kUart0Base + 0x08U); }
volatile std::uint32_t& uartBaudDiv() { return reg(kUart0Base + 0x10U); }
constexpr std::uint32_t kUartStateTxFull = 1U << 0;
constexpr std::uint32_t kUartStateRxFull = 1U << 1;
constexpr std::uint32_t kUartStateRxOverrun = 1U << 3;  // write 1 to clear
volatile std::uint32_t& uartIntClear() { return reg(kUart0Base + 0x0CU); }
constexpr std::uint32_t kUartCtrlTxEnable = 1U << 0;
constexpr std::uint32_t kUartCtrlRxEnable = 1U << 1;
constexpr std::uint32_t kUartCtrlRxInterruptEnable = 1U << 3;
constexpr std::uint32_t kUartIntRx = 1U << 1;

// The NVIC (ARMv7-M): interrupt set-enable and clear-pending registers of IRQs 0–31. UART0's
// receive interrupt is IRQ 0 on the AN386 image.
volatile std::uint32_t& nvicIser0() { return reg(0xE000E100U); }
volatile std::uint32_t& nvicIcpr0() { return reg(0xE000E280U); }
constexpr std::uint32_t kUart0RxIrq = 1U << 0;
constexpr std::uint32_t kTimer1Irq = 1U << 9;

// CMSDK APB timer: a 32-bit down-counter reloaded from RELOAD when it reaches zero.
volatile std::uint32_t& timerCtrl() { return reg(kTimer0Base + 0x00U); }
volatile std::uint32_t& timerValue() { return reg(kTimer0Base + 0x04U); }
volatile std::uint32_t& timerReload() { return reg(kTimer0Base + 0x08U); }
constexpr std::uint32_t kTimerCtrlEnable = 1U << 0;  // counts the system clock (bits 1, 2: external input off)
constexpr std::uint32_t kTimerCtrlInterruptEnable = 1U << 3;
volatile std::uint32_t& timer1Ctrl() { return reg(kTimer1Base + 0x00U); }
volatile std::uint32_t& timer1Value() { return reg(kTimer1Base + 0x04U); }
volatile std::uint32_t& timer1Reload() { return reg(kTimer1Base + 0x08U); }
volatile std::uint32_t& timer1IntStatus() { return reg(kTimer1Base + 0x0CU); }  // write 1 to clear

std::uint32_t rx_overruns = 0;

// Not zeroed by the startup code (section .noinit, mps2_an386.ld), so it counts warm resets.
[[gnu::section(".noinit")]] std::uint32_t boot_counter;

// The finaliser of MurmurHash3: consecutive counters give unrelated-looking ids.
std::uint32_t mix(std::uint32_t h) {
  h ^= h >> 16;
  h *= 0x85EBCA6BU;
  h ^= h >> 13;
  h *= 0xC2B2AE35U;
  h ^= h >> 16;
  return h;
}

}  // namespace

void init() {
  uartBaudDiv() = kSystemClock_Hz / kLinkBaud;  // 217 (QEMU accepts any divider from 16 up)
  // The receive interrupt only wakes the core from WFI (uartWaitForInput); with PRIMASK set it
  // is never taken, so there is no handler and no concurrency.
  asm volatile("cpsid i" ::: "memory");
  uartCtrl() = kUartCtrlTxEnable | kUartCtrlRxEnable | kUartCtrlRxInterruptEnable;
  nvicIser0() = kUart0RxIrq;
  // QEMU's model of this UART (7.2) asks its character backend for input again only when the
  // data register is read, not when the receiver is enabled: without this read, input that
  // arrives before the first byte would wait until something else wakes QEMU's main loop —
  // possibly for ever. The receive buffer is empty here (the receiver was off), so nothing is lost.
  const std::uint32_t discarded = uartData();
  static_cast<void>(discarded);

  timerCtrl() = 0;
  timerReload() = 0xFFFFFFFFU;
  timerValue() = 0xFFFFFFFFU;
  timerCtrl() = kTimerCtrlEnable;
}

bool uartRead(std::uint8_t& byte) {
  const std::uint32_t state = uartState();
  if ((state & kUartStateRxOverrun) != 0U) {
    ++rx_overruns;
    uartState() = kUartStateRxOverrun;
  }
  if ((state & kUartStateRxFull) == 0U) return false;
  byte = static_cast<std::uint8_t>(uartData() & 0xFFU);
  return true;
}

void uartWaitForInput() {
  while ((uartState() & kUartStateRxFull) == 0U) {
    // A pending interrupt wakes WFI even while PRIMASK masks it (ARMv7-M); one that became
    // pending after the check above makes WFI return at once, so no byte is slept through.
    asm volatile("wfi" ::: "memory");
    uartIntClear() = kUartIntRx;
    nvicIcpr0() = kUart0RxIrq;
  }
}

std::size_t uartReceiveUpToDelimiter(std::uint8_t* buffer, std::size_t capacity) {
  std::size_t size = 0;
  while (size < capacity) {
    std::uint8_t byte = 0;
    if (!uartRead(byte)) {
      uartWaitForInput();
      continue;
    }
    buffer[size++] = byte;
    if (byte == 0x00) break;
  }
  return size;
}

void startSampleClock(std::uint32_t period_ticks) {
  timer1Ctrl() = 0;
  timer1Reload() = period_ticks - 1U;  // reload value n: a tick every n + 1 clocks
  timer1Value() = period_ticks - 1U;
  timer1IntStatus() = 1U;
  timer1Ctrl() = kTimerCtrlEnable | kTimerCtrlInterruptEnable;
  nvicIser0() = kTimer1Irq;  // wakes WFI only: PRIMASK keeps it from being taken (init)
}

bool takeSampleTick() {
  if ((timer1IntStatus() & 1U) == 0U) return false;
  timer1IntStatus() = 1U;
  nvicIcpr0() = kTimer1Irq;
  return true;
}

void waitForEvent() {
  // As uartWaitForInput: an interrupt that became pending after these checks makes WFI return at
  // once. The timer's status stays set until takeSampleTick clears it.
  if ((uartState() & kUartStateRxFull) != 0U || (timer1IntStatus() & 1U) != 0U) return;
  asm volatile("wfi" ::: "memory");
  uartIntClear() = kUartIntRx;
  nvicIcpr0() = kUart0RxIrq;
}

void uartWrite(const std::uint8_t* data, std::size_t size) {
  for (std::size_t i = 0; i < size; ++i) {
    while ((uartState() & kUartStateTxFull) != 0U) {
    }
    uartData() = data[i];
  }
}

std::uint32_t uartRxOverruns() { return rx_overruns; }

std::uint32_t timerNow() { return timerValue(); }

TimerCalibration calibrateInstructionTimer() {
  TimerCalibration c;
  // 0.2 M and 2.2 M instructions: the difference, 2 M instructions, is 50 000 ticks, so the
  // ±1-tick reading error is 0.002 %, and the run takes a few ms of QEMU's time.
  c.short_iterations = 100000U;
  c.long_iterations = 1100000U;

  std::uint32_t start = timerNow();
  doggyCalibrationLoop(c.short_iterations);
  c.short_ticks = ticksBetween(start, timerNow());

  start = timerNow();
  doggyCalibrationLoop(c.long_iterations);
  c.long_ticks = ticksBetween(start, timerNow());

  const std::uint32_t measured = kInstructionsPerTimerTick * (c.long_ticks - c.short_ticks);
  const std::uint32_t known = 2U * (c.long_iterations - c.short_iterations);
  const std::uint32_t error = measured > known ? measured - known : known - measured;
  c.valid = c.long_ticks > c.short_ticks && error <= 2U * kInstructionsPerTimerTick;
  return c;
}

std::uint32_t bootId() {
  ++boot_counter;
  const std::uint32_t id = mix(boot_counter);
  return id != 0U ? id : 1U;  // 0 is what a zeroed header field would hold
}

}  // namespace doggy::fw::board
