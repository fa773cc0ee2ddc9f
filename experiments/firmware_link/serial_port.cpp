#include "serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

namespace doggy::experiments {
namespace {

struct BaudCode {
  int baud;
  speed_t code;
};
constexpr BaudCode kBauds[] = {{9600, B9600},       {19200, B19200},     {38400, B38400},     {57600, B57600},
                               {115200, B115200},   {230400, B230400},   {460800, B460800},   {500000, B500000},
                               {576000, B576000},   {921600, B921600},   {1000000, B1000000}, {1152000, B1152000},
                               {1500000, B1500000}, {2000000, B2000000}, {2500000, B2500000}, {3000000, B3000000},
                               {3500000, B3500000}, {4000000, B4000000}};

std::string lastError() { return std::strerror(errno); }

}  // namespace

bool isSupportedBaud(int baud) {
  for (const BaudCode& b : kBauds) {
    if (b.baud == baud) return true;
  }
  return false;
}

SerialPort::SerialPort(const std::filesystem::path& device, int baud) : device_(device), baud_(baud) {
  speed_t code = B0;
  for (const BaudCode& b : kBauds) {
    if (b.baud == baud) code = b.code;
  }
  if (code == B0) throw SerialPortError(fmt::format("{}: unsupported baud rate {}", device.string(), baud));
  fd_ = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC | O_NONBLOCK);
  if (fd_ < 0) throw SerialPortError(fmt::format("cannot open {}: {}", device.string(), lastError()));
  termios tio{};
  if (::tcgetattr(fd_, &tio) != 0) {
    const std::string why = lastError();
    ::close(fd_);
    throw SerialPortError(fmt::format("{} is not a serial device: {}", device.string(), why));
  }
  ::cfmakeraw(&tio);
  tio.c_cflag |= CLOCAL | CREAD;
  tio.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | CRTSCTS);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  ::cfsetispeed(&tio, code);
  ::cfsetospeed(&tio, code);
  if (::tcsetattr(fd_, TCSANOW, &tio) != 0) {
    const std::string why = lastError();
    ::close(fd_);
    throw SerialPortError(fmt::format("cannot configure {}: {}", device.string(), why));
  }
  ::tcflush(fd_, TCIOFLUSH);
}

SerialPort::~SerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

void SerialPort::write(const std::uint8_t* data, std::size_t size) {
  std::size_t done = 0;
  while (done < size) {
    const ssize_t n = ::write(fd_, data + done, size - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) {
      throw LinkError(fmt::format("{}: write failed: {}", describe(), lastError()));
    }
    pollfd p{fd_, POLLOUT, 0};
    if (::poll(&p, 1, 1000) == 0) throw LinkError(fmt::format("{}: the device takes no more bytes (1 s)", describe()));
  }
}

bool SerialPort::read(std::vector<std::uint8_t>& out, std::chrono::milliseconds timeout) {
  pollfd p{fd_, POLLIN, 0};
  const int ready = ::poll(&p, 1, static_cast<int>(timeout.count()));
  if (ready < 0 && errno != EINTR) throw LinkError(fmt::format("{}: poll failed: {}", describe(), lastError()));
  if (ready <= 0) return false;
  if ((p.revents & (POLLERR | POLLNVAL)) != 0) throw LinkError(fmt::format("{}: the device failed", describe()));
  std::uint8_t buffer[4096];
  const ssize_t n = ::read(fd_, buffer, sizeof(buffer));
  if (n < 0 && errno != EAGAIN && errno != EINTR) {
    throw LinkError(fmt::format("{}: read failed: {}", describe(), lastError()));
  }
  if (n <= 0) {
    if ((p.revents & POLLHUP) != 0) throw LinkError(fmt::format("{}: the device hung up", describe()));
    return false;
  }
  out.insert(out.end(), buffer, buffer + n);
  return true;
}

std::string SerialPort::describe() const { return fmt::format("{} ({} baud)", device_.string(), baud_); }

}  // namespace doggy::experiments
