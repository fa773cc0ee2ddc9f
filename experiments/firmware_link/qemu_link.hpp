#pragma once
// Processor in the loop, the PC's end of the wire: a Cortex-M4 firmware image running in QEMU's
// model of ARM's MPS2 board with the AN386 image, its UART0 connected to this process.
//
//   qemu-system-arm -machine mps2-an386 -nodefaults -display none -monitor none
//                   -chardev stdio,id=link,signal=off -serial chardev:link
//                   -icount shift=0 -kernel IMAGE.elf
//
// (With QemuLinkOptions::uart_on_pty, UART0 is a pseudo-terminal instead: `-chardev pty`.)
// UART0 is QEMU's standard input and output, which are pipes to this process: binary-clean (no
// terminal, no monitor multiplexer interpreting Ctrl-A), no port or socket path to pick, and
// QEMU's end closes when QEMU exits. `-icount shift=0` makes QEMU's virtual clock advance 1 ns
// per guest instruction, which turns the board's 25 MHz timer into an instruction counter (one
// tick = 40 instructions; docs/firmware.md). QEMU's standard error is collected for messages.
//
// The images are built by the m4 preset into build/m4/firmware/; m4FirmwareDirectory() says
// where this process looks for them.

#include <sys/types.h>

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "firmware_session.hpp"

namespace doggy::experiments {

/// QEMU could not be started or stopped working: the message says what to install or build, or
/// what QEMU said.
class QemuLinkError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The folder with the Cortex-M4 firmware images: the environment variable DOGGY_M4_ELF_DIR if
/// it is set and not empty, else the m4 preset's output folder of this source tree
/// (<source>/build/m4/firmware, compiled in; the CMake cache variable DOGGY_M4_BUILD_DIR moves it).
std::filesystem::path m4FirmwareDirectory();
/// m4FirmwareDirectory() / (name + ".elf"), e.g. m4FirmwareImage("doggy_fw_link_echo").
std::filesystem::path m4FirmwareImage(std::string_view name);

/// Why `image` cannot be a firmware image of this project, or "" if it can: it must be a 32-bit
/// little-endian ARM ELF executable and, `with_firmware_core`, hold the firmware core (its symbol
/// doggy::fw::Firmware; the link-echo test image does not). QEMU given anything else ends in a
/// register dump (doggy pil --image /bin/true did).
std::string firmwareImageProblem(const std::filesystem::path& image, bool with_firmware_core = true);

/// The QEMU program: a path, or a name looked up in PATH. Empty if not found.
std::filesystem::path findQemu(const std::string& program = "qemu-system-arm");

struct QemuLinkOptions {
  std::filesystem::path image;            ///< the firmware ELF (m4FirmwareImage)
  std::string qemu = "qemu-system-arm";   ///< a path, or a name looked up in PATH
  /// QEMU's -icount shift: 2^shift ns of virtual time per instruction. The board's instruction
  /// timer assumes 0 (board.hpp); any other value makes its boot calibration fail.
  int icount_shift = 0;
  /// How long QEMU may take to exit after SIGTERM before it is killed.
  std::chrono::milliseconds shutdown_timeout{2000};
  /// UART0 on a pseudo-terminal instead of this process's pipes (`-chardev pty`), for programs
  /// that open a serial device — `doggy deploy --port` with the free-running image. QEMU then
  /// runs on the host's clock (no -icount: the image keeps real time) and ptyDevice() names the
  /// terminal; write() and read() are not available.
  bool uart_on_pty = false;
};

/// One running QEMU with one firmware image. Starting checks that QEMU and the image exist; the
/// destructor stops QEMU (SIGTERM, then SIGKILL) and reaps it. QEMU also dies with this process
/// (PR_SET_PDEATHSIG), so a crashed test leaves no emulator behind.
class QemuLink final : public FirmwareTransport {
 public:
  /// Starts QEMU. Throws QemuLinkError: the image not found (build it with the m4 preset), QEMU
  /// not found (install the Debian package qemu-system-arm), or QEMU not starting.
  explicit QemuLink(QemuLinkOptions options);
  ~QemuLink() override;
  QemuLink(const QemuLink&) = delete;
  QemuLink& operator=(const QemuLink&) = delete;

  /// Sends all `size` bytes to the board's UART. While QEMU's input is full it reads QEMU's
  /// output (kept for read()), so neither side can block the other. Throws QemuLinkError if QEMU
  /// has exited.
  void write(const std::uint8_t* data, std::size_t size) override;
  /// Appends what the board has sent to `out`, waiting up to `timeout` for at least one byte.
  /// Returns false on timeout; throws QemuLinkError if QEMU has exited.
  bool read(std::vector<std::uint8_t>& out, std::chrono::milliseconds timeout) override;
  /// "QEMU mps2-an386 (pid N): IMAGE".
  std::string describe() const override;

  /// Stops QEMU: SIGTERM, SIGKILL after the shutdown timeout; reaps it. Idempotent.
  void shutdown() noexcept;
  bool running() const { return pid_ > 0; }
  pid_t pid() const { return pid_; }
  /// With uart_on_pty: the pseudo-terminal of UART0 (e.g. /dev/pts/3), else empty.
  const std::string& ptyDevice() const { return pty_device_; }
  /// The command line QEMU was started with.
  const std::vector<std::string>& commandLine() const { return command_; }
  /// What QEMU wrote to its standard error so far.
  const std::string& qemuMessages() const { return stderr_text_; }

 private:
  struct PumpResult {
    bool read_bytes = false;  ///< UART output arrived (appended to rx_)
    bool writable = false;    ///< QEMU's input has room
  };
  // One wait of up to `timeout_ms` for QEMU's output (UART bytes into rx_, messages into
  // stderr_text_) or, if `want_write`, for room in its input. Throws if QEMU has gone.
  PumpResult pump(int timeout_ms, bool want_write);
  // uart_on_pty: reads QEMU's output until it names the terminal (pty_device_).
  /// Forks and execs QEMU on command_ with its UART on a socket pair and its stderr on a pipe.
  void spawn(const std::filesystem::path& qemu);
  void awaitPtyDevice();
  // Reaps QEMU, and throws QemuLinkError with `what`, its exit status and its messages.
  [[noreturn]] void failExited(const std::string& what);

  QemuLinkOptions options_;
  std::vector<std::string> command_;
  pid_t pid_ = -1;
  int stdin_fd_ = -1;   // QEMU's standard input: bytes to the UART
  int stdout_fd_ = -1;  // QEMU's standard output: bytes from the UART
  int stderr_fd_ = -1;
  std::vector<std::uint8_t> rx_;
  std::string stderr_text_;
  std::string pty_device_;
};

}  // namespace doggy::experiments
