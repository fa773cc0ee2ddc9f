#pragma once
// A serial device (a USB–UART adapter to the robot's microcontroller, or a pseudo-terminal in
// tests) as a FirmwareTransport: raw 8N1 with no flow control, no echo and no line discipline,
// so every byte of the link's frames passes untouched.

#include <chrono>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "firmware_session.hpp"

namespace doggy::experiments {

/// The device cannot be opened or configured; the message names it and the reason.
class SerialPortError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The baud rates termios offers on Linux up to 4 Mbaud; others are refused.
bool isSupportedBaud(int baud);

class SerialPort final : public FirmwareTransport {
 public:
  SerialPort(const std::filesystem::path& device, int baud);
  ~SerialPort() override;
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  void write(const std::uint8_t* data, std::size_t size) override;
  bool read(std::vector<std::uint8_t>& out, std::chrono::milliseconds timeout) override;
  std::string describe() const override;

 private:
  std::filesystem::path device_;
  int baud_;
  int fd_ = -1;
};

}  // namespace doggy::experiments
