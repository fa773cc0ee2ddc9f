#include "qemu_link.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>

#ifndef DOGGY_M4_ELF_DIR
#error "DOGGY_M4_ELF_DIR (the m4 preset's firmware folder) is defined by experiments/CMakeLists.txt"
#endif

namespace doggy::experiments {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// A write to QEMU's input that makes no progress for this long means the board stopped
// reading (a hung or faulted firmware): give up rather than block the caller for ever.
constexpr std::chrono::milliseconds kWriteStallTimeout{10000};

bool isExecutable(const fs::path& path) {
  std::error_code error;
  return fs::is_regular_file(path, error) && ::access(path.c_str(), X_OK) == 0;
}

std::string errnoText(const char* what) { return std::string(what) + ": " + std::strerror(errno); }

void closeFd(int& fd) {
  if (fd >= 0) ::close(fd);
  fd = -1;
}

void setNonBlocking(int fd) {
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) < 0) {
    throw QemuLinkError("doggy: QEMU link: " + errnoText("fcntl"));
  }
}

int millisecondsUntil(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
  return left <= 0 ? 0 : static_cast<int>(left);
}

std::string exitStatusText(int status) {
  if (WIFEXITED(status)) return "exit status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) return std::string("signal ") + ::strsignal(WTERMSIG(status));
  return "status " + std::to_string(status);
}

/// The QEMU command line: the MPS2 AN386 board, no default devices, UART0 on stdio (lockstep,
/// with -icount) or on a pseudo-terminal (free-running, doggy deploy), the image as kernel.
std::vector<std::string> qemuCommandLine(const QemuLinkOptions& options, const fs::path& qemu) {
  std::vector<std::string> command = {qemu.string(),
                                      "-machine", "mps2-an386",
                                      "-nodefaults",  // no default serial, parallel or monitor devices
                                      "-display", "none",
                                      "-monitor", "none"};
  if (options.uart_on_pty) {
    // QEMU names the terminal on its standard output ("char device redirected to …").
    command.insert(command.end(), {"-chardev", "pty,id=link", "-serial", "chardev:link"});
  } else {
    command.insert(command.end(), {"-chardev", "stdio,id=link,signal=off",  // UART0 = stdin/stdout; Ctrl-C is a byte
                                   "-serial", "chardev:link",
                                   "-icount", "shift=" + std::to_string(options.icount_shift)});
  }
  command.insert(command.end(), {"-kernel", options.image.string()});
  return command;
}

}  // namespace

fs::path m4FirmwareDirectory() {
  if (const char* dir = std::getenv("DOGGY_M4_ELF_DIR"); dir != nullptr && *dir != '\0') return fs::path(dir);
  return fs::path(DOGGY_M4_ELF_DIR);
}

fs::path m4FirmwareImage(std::string_view name) { return m4FirmwareDirectory() / (std::string(name) + ".elf"); }

fs::path findQemu(const std::string& program) {
  if (program.find('/') != std::string::npos) return isExecutable(program) ? fs::path(program) : fs::path();
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / program;
    if (isExecutable(candidate)) return candidate;
  }
  return {};
}

std::string firmwareImageProblem(const fs::path& image, bool with_firmware_core) {
  constexpr std::uintmax_t kMaxImageBytes = 64U << 20U;  // the boards have 4 MB of flash or less
  std::error_code error;
  if (!fs::is_regular_file(image, error)) return "is not a file";
  const std::uintmax_t size = fs::file_size(image, error);
  if (error || size > kMaxImageBytes) return "is larger than any firmware image (64 MB)";
  std::string bytes(static_cast<std::size_t>(size), '\0');
  std::ifstream stream(image, std::ios::binary);
  if (!stream.read(bytes.data(), static_cast<std::streamsize>(size))) return "cannot be read";
  // ELF header (System V ABI): magic, EI_CLASS 1 = 32-bit, EI_DATA 1 = little-endian, e_type 2 =
  // executable, e_machine 40 = ARM (both little-endian 16-bit words at offsets 16 and 18).
  if (bytes.size() < 52 || bytes.compare(0, 4, "\x7f" "ELF") != 0) return "is not an ELF file";
  const auto word = [&bytes](std::size_t at) {
    return static_cast<unsigned>(static_cast<unsigned char>(bytes[at])) |
           static_cast<unsigned>(static_cast<unsigned char>(bytes[at + 1])) << 8U;
  };
  if (bytes[4] != 1 || bytes[5] != 1) return "is not a 32-bit little-endian ELF file (an ARM Cortex-M image is)";
  if (word(18) != 40) return "is an ELF file for another machine (e_machine " + std::to_string(word(18)) + "), not ARM";
  if (word(16) != 2) return "is an ARM ELF file but not an executable";
  if (with_firmware_core && bytes.find("doggy2fw8Firmware") == std::string::npos) {
    return "is an ARM executable without this project's firmware (no doggy::fw::Firmware in its symbols)";
  }
  return {};
}

QemuLink::QemuLink(QemuLinkOptions options) : options_(std::move(options)) {
  std::error_code error;
  if (!fs::is_regular_file(options_.image, error)) {
    throw QemuLinkError("doggy: firmware image '" + options_.image.string() +
                        "' not found. Build it with `cmake --preset m4 && cmake --build --preset m4` "
                        "(or set DOGGY_M4_ELF_DIR to the folder that holds it).");
  }
  const fs::path qemu = findQemu(options_.qemu);
  if (qemu.empty()) {
    throw QemuLinkError("doggy: QEMU ('" + options_.qemu +
                        "') was not found. Install the Debian package 'qemu-system-arm' "
                        "(scripts/install-deps.sh installs it).");
  }
  if (const std::string problem = firmwareImageProblem(options_.image, false); !problem.empty()) {
    throw QemuLinkError("doggy: firmware image '" + options_.image.string() + "' " + problem);
  }

  command_ = qemuCommandLine(options_, qemu);
  spawn(qemu);
  try {
    setNonBlocking(stdin_fd_);
    setNonBlocking(stderr_fd_);
    if (options_.uart_on_pty) awaitPtyDevice();
  } catch (...) {
    shutdown();  // the destructor does not run for a constructor that throws
    throw;
  }
}

void QemuLink::spawn(const fs::path& qemu) {
  std::vector<char*> argv;
  for (std::string& arg : command_) argv.push_back(arg.data());
  argv.push_back(nullptr);

  // The UART on a socket pair: this end writes with MSG_NOSIGNAL, so a QEMU that died gives an
  // error here instead of SIGPIPE for the whole process.
  std::array<int, 2> uart{-1, -1};
  std::array<int, 2> err{-1, -1};
  std::array<int, 2> exec_status{-1, -1};  // the child's errno if exec fails; closes on success
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, uart.data()) != 0 ||
      ::pipe2(err.data(), O_CLOEXEC) != 0 || ::pipe2(exec_status.data(), O_CLOEXEC) != 0) {
    const std::string message = errnoText("socketpair/pipe");
    for (int fd : {uart[0], uart[1], err[0], err[1], exec_status[0], exec_status[1]}) {
      if (fd >= 0) ::close(fd);
    }
    throw QemuLinkError("doggy: QEMU link: " + message);
  }

  const pid_t parent = ::getpid();
  const pid_t child = ::fork();
  if (child == 0) {
    // Only async-signal-safe calls from here to exec: the parent may have other threads.
    // The child dies with the thread that forked it, so no emulator outlives its user.
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(uart[1], STDIN_FILENO);
    ::dup2(uart[1], STDOUT_FILENO);
    ::dup2(err[1], STDERR_FILENO);
    // dup2 onto itself (a parent without standard streams) would keep close-on-exec set.
    for (int fd = STDIN_FILENO; fd <= STDERR_FILENO; ++fd) ::fcntl(fd, F_SETFD, 0);
    ::execv(argv[0], argv.data());
    const int e = errno;
    ssize_t ignored = ::write(exec_status[1], &e, sizeof(e));
    static_cast<void>(ignored);
    ::_exit(127);
  }
  const int fork_errno = errno;
  ::close(uart[1]);
  ::close(err[1]);
  ::close(exec_status[1]);
  if (child < 0) {
    ::close(uart[0]);
    ::close(err[0]);
    ::close(exec_status[0]);
    errno = fork_errno;
    throw QemuLinkError("doggy: QEMU link: " + errnoText("fork"));
  }
  pid_ = child;
  stdin_fd_ = uart[0];
  stdout_fd_ = uart[0];
  stderr_fd_ = err[0];

  int exec_errno = 0;
  ssize_t n = 0;
  do {
    n = ::read(exec_status[0], &exec_errno, sizeof(exec_errno));
  } while (n < 0 && errno == EINTR);
  ::close(exec_status[0]);
  if (n > 0) {
    shutdown();
    throw QemuLinkError("doggy: could not run " + qemu.string() + ": " + std::strerror(exec_errno));
  }
}

void QemuLink::awaitPtyDevice() {
  constexpr std::string_view kPrefix = "char device redirected to ";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (true) {
    const std::string text(rx_.begin(), rx_.end());
    if (const std::size_t at = text.find(kPrefix); at != std::string::npos) {
      const std::size_t start = at + kPrefix.size();
      const std::size_t end = text.find_first_of(" \n", start);
      if (end != std::string::npos) {
        pty_device_ = text.substr(start, end - start);
        rx_.clear();
        return;
      }
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      failExited("doggy: QEMU did not name the pseudo-terminal of its UART within 10 s");
    }
    pump(static_cast<int>(left.count()), false);
  }
}

QemuLink::~QemuLink() { shutdown(); }

std::string QemuLink::describe() const {
  return "QEMU mps2-an386 (pid " + std::to_string(pid_) + "): " + options_.image.string();
}

void QemuLink::failExited(const std::string& what) {
  // Its exit status (given a second to exit: the UART closes just before), then the rest of its
  // messages, complete once it has exited.
  std::string status = "still running; stopped";
  if (pid_ > 0) {
    int raw = 0;
    pid_t r = 0;
    for (int i = 0; i < 200 && (r = ::waitpid(pid_, &raw, WNOHANG)) == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (r == pid_) {
      status = exitStatusText(raw);
      pid_ = -1;
    }
  }
  while (stderr_fd_ >= 0) {
    std::array<char, 4096> buffer{};
    const ssize_t n = ::read(stderr_fd_, buffer.data(), buffer.size());
    if (n <= 0) break;
    stderr_text_.append(buffer.data(), static_cast<std::size_t>(n));
  }
  shutdown();
  std::string message = "doggy: " + what + " (QEMU " + status + ")";
  if (!stderr_text_.empty()) message += "; QEMU said: " + stderr_text_;
  while (!message.empty() && message.back() == '\n') message.pop_back();
  throw QemuLinkError(message);
}

QemuLink::PumpResult QemuLink::pump(int timeout_ms, bool want_write) {
  PumpResult result;
  if (pid_ <= 0) failExited("QEMU is not running");
  std::array<pollfd, 2> fds{};
  fds[0] = {stdout_fd_, static_cast<short>(POLLIN | (want_write ? POLLOUT : 0)), 0};
  fds[1] = {stderr_fd_, POLLIN, 0};
  const nfds_t count = stderr_fd_ >= 0 ? 2 : 1;
  int ready = 0;
  do {
    ready = ::poll(fds.data(), count, timeout_ms);
  } while (ready < 0 && errno == EINTR);
  if (ready < 0) throw QemuLinkError("doggy: QEMU link: " + errnoText("poll"));
  if (ready == 0) return result;

  if (count == 2 && (fds[1].revents & (POLLIN | POLLHUP)) != 0) {
    std::array<char, 4096> buffer{};
    const ssize_t n = ::read(stderr_fd_, buffer.data(), buffer.size());
    if (n > 0) {
      stderr_text_.append(buffer.data(), static_cast<std::size_t>(n));
    } else if (n == 0) {
      closeFd(stderr_fd_);  // QEMU closed its standard error (it is exiting); the UART tells
    }
  }
  if ((fds[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
    constexpr std::size_t kChunk = 65536;
    const std::size_t old_size = rx_.size();
    rx_.resize(old_size + kChunk);
    const ssize_t n = ::read(stdout_fd_, rx_.data() + old_size, kChunk);
    rx_.resize(old_size + (n > 0 ? static_cast<std::size_t>(n) : 0U));
    if (n > 0) {
      result.read_bytes = true;
    } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
      failExited("QEMU closed the board's UART");
    }
  }
  result.writable = (fds[0].revents & POLLOUT) != 0;
  return result;
}

void QemuLink::write(const std::uint8_t* data, std::size_t size) {
  if (options_.uart_on_pty) throw std::logic_error("QemuLink::write: the UART is on " + pty_device_ + ", not on pipes");
  auto stall_deadline = Clock::now() + kWriteStallTimeout;
  while (size > 0) {
    const ssize_t n = ::send(stdin_fd_, data, size, MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) {
      data += n;
      size -= static_cast<std::size_t>(n);
      stall_deadline = Clock::now() + kWriteStallTimeout;
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK) failExited(errnoText("writing to the board's UART"));
    // QEMU's input is full: read its output meanwhile (the board may be waiting for room to
    // send), until there is room again.
    if (Clock::now() >= stall_deadline) {
      throw QemuLinkError("doggy: the board has taken no input for " +
                          std::to_string(kWriteStallTimeout.count() / 1000) + " s (" + describe() + ")");
    }
    pump(millisecondsUntil(stall_deadline), true);
  }
}

bool QemuLink::read(std::vector<std::uint8_t>& out, std::chrono::milliseconds timeout) {
  if (options_.uart_on_pty) throw std::logic_error("QemuLink::read: the UART is on " + pty_device_ + ", not on pipes");
  const auto deadline = Clock::now() + timeout;
  // Take what is already waiting, so a caller that reads in a loop always sees the newest bytes.
  pump(0, false);
  while (rx_.empty()) {
    const int left = millisecondsUntil(deadline);
    if (left == 0) return false;
    pump(left, false);
  }
  out.insert(out.end(), rx_.begin(), rx_.end());
  rx_.clear();
  return true;
}

void QemuLink::shutdown() noexcept {
  closeFd(stdin_fd_);
  stdout_fd_ = -1;  // the same socket as stdin_fd_
  closeFd(stderr_fd_);
  if (pid_ <= 0) return;
  ::kill(pid_, SIGTERM);
  const auto deadline = Clock::now() + options_.shutdown_timeout;
  while (true) {
    int status = 0;
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_ || (r < 0 && errno == ECHILD)) break;  // reaped (ECHILD: by someone else)
    if (Clock::now() >= deadline) {
      ::kill(pid_, SIGKILL);
      while (::waitpid(pid_, &status, 0) < 0 && errno == EINTR) {
      }
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  pid_ = -1;
}

}  // namespace doggy::experiments
