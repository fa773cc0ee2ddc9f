#include "doggy/fw/link_frame.hpp"

namespace doggy::fw {

std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc) {
  // Half-byte table: 64 bytes of constants instead of 1 KiB, about 2 table steps per byte — the
  // link moves a few kB per 20 ms, well within a Cortex-M4's budget.
  static constexpr std::uint32_t kNibble[16] = {
      0x00000000U, 0x1DB71064U, 0x3B6E20C8U, 0x26D930ACU, 0x76DC4190U, 0x6B6B51F4U, 0x4DB26158U, 0x5005713CU,
      0xEDB88320U, 0xF00F9344U, 0xD6D6A3E8U, 0xCB61B38CU, 0x9B64C2B0U, 0x86D3D2D4U, 0xA00AE278U, 0xBDBDF21CU};
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) {
    crc ^= data[i];
    crc = (crc >> 4) ^ kNibble[crc & 0x0FU];
    crc = (crc >> 4) ^ kNibble[crc & 0x0FU];
  }
  return ~crc;
}

std::size_t cobsEncode(const std::uint8_t* in, std::size_t size, std::uint8_t* out, std::size_t out_capacity) {
  if (out_capacity == 0) return 0;
  std::size_t code_at = 0;  // where the current block's code byte goes
  std::size_t written = 1;
  std::uint8_t code = 1;
  for (std::size_t i = 0; i < size; ++i) {
    if (in[i] == 0x00) {
      out[code_at] = code;
      if (written >= out_capacity) return 0;
      code_at = written++;
      code = 1;
      continue;
    }
    if (written >= out_capacity) return 0;
    out[written++] = in[i];
    if (++code == 0xFF) {  // a full block of 254 data bytes: close it
      out[code_at] = code;
      if (i + 1 == size) return written;  // the input ends with it: no further code byte
      if (written >= out_capacity) return 0;
      code_at = written++;
      code = 1;
    }
  }
  out[code_at] = code;
  return written;
}

std::size_t cobsDecode(const std::uint8_t* in, std::size_t size, std::uint8_t* out, std::size_t out_capacity) {
  std::size_t read = 0;
  std::size_t written = 0;
  while (read < size) {
    const std::uint8_t code = in[read++];
    if (code == 0x00) return 0;
    const std::size_t data = static_cast<std::size_t>(code) - 1;
    if (read + data > size || written + data > out_capacity) return 0;
    for (std::size_t i = 0; i < data; ++i) {
      if (in[read] == 0x00) return 0;
      out[written++] = in[read++];
    }
    // A block shorter than 254 data bytes stands for a zero, except at the very end.
    if (code != 0xFF && read < size) {
      if (written >= out_capacity) return 0;
      out[written++] = 0x00;
    }
  }
  return written;
}

bool isMessageType(std::uint8_t value) { return value >= 1 && value <= 7; }

namespace detail {
void writeLe16(std::uint8_t* out, std::uint16_t value) {
  out[0] = static_cast<std::uint8_t>(value & 0xFFU);
  out[1] = static_cast<std::uint8_t>(value >> 8);
}
void writeLe32(std::uint8_t* out, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<std::uint8_t>((value >> (8 * i)) & 0xFFU);
}
std::uint16_t readLe16(const std::uint8_t* in) {
  return static_cast<std::uint16_t>(in[0] | (static_cast<std::uint16_t>(in[1]) << 8));
}
std::uint32_t readLe32(const std::uint8_t* in) {
  return static_cast<std::uint32_t>(in[0]) | (static_cast<std::uint32_t>(in[1]) << 8) |
         (static_cast<std::uint32_t>(in[2]) << 16) | (static_cast<std::uint32_t>(in[3]) << 24);
}
}  // namespace detail

}  // namespace doggy::fw
