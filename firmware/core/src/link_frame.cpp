#include "doggy/fw/link_frame.hpp"

#include <cstring>

namespace doggy::fw {

std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc) {
  std::uint32_t reg = ~crc;
  std::size_t i = 0;
  for (; i + 4 <= size; i += 4) reg = detail::crc32Word(reg, detail::readLe32(data + i));
  for (; i < size; ++i) reg = detail::crc32Step(reg, data[i]);
  return ~reg;
}

namespace {

// Two forms of the same COBS encoder. Both write each output byte at or before the input byte it
// came from when `in` starts size / 254 + 1 bytes into `out`, so encodeFrame can encode in place.

// With room for the largest encoding (the case of every frame): a block at a time, copying the
// run of non-zero bytes with pointers in registers, a word at a time where it can (measured on
// the Cortex-M4 in QEMU: about 3 instructions per non-zero byte, 10 to 30 per zero byte).
std::size_t cobsEncodeRoomy(const std::uint8_t* in, std::size_t size, std::uint8_t* out) {
  const std::uint8_t* read = in;
  const std::uint8_t* const in_end = in + size;
  std::uint8_t* write = out;
  for (;;) {
    std::uint8_t* code_at = write++;
    // Zeros right away: empty blocks, the commonest in a payload of small integers.
    while (read != in_end && *read == 0x00) {
      *code_at = 0x01;
      code_at = write++;
      ++read;
    }
    const std::uint8_t* const block_end = in_end - read > 254 ? read + 254 : in_end;
    const std::uint8_t* const run_start = read;
    // Four bytes at a time while none is zero (one unaligned word load and store each on the
    // Cortex-M4; in place, the store only covers bytes already loaded), then byte by byte.
    while (block_end - read >= 4) {
      const std::uint32_t word = detail::readLe32(read);
      if (detail::hasZeroByte(word)) break;
      detail::writeLe32(write, word);
      read += 4;
      write += 4;
    }
    while (read != block_end && *read != 0x00) *write++ = *read++;
    const auto run = static_cast<std::size_t>(read - run_start);
    *code_at = static_cast<std::uint8_t>(run + 1);  // 0xFF for a full block of 254
    if (read == in_end) return static_cast<std::size_t>(write - out);  // the last block
    if (run < 254) ++read;  // the zero this block stands for; a full block stands for none
  }
}

// Into a smaller buffer: byte by byte, testing the capacity before every write.
std::size_t cobsEncodeChecked(const std::uint8_t* in, std::size_t size, std::uint8_t* out, std::size_t out_capacity) {
  if (out_capacity == 0) return 0;
  std::size_t code_at = 0;
  std::size_t written = 1;
  unsigned code = 1;
  for (std::size_t i = 0; i < size; ++i) {
    if (in[i] != 0x00) {
      if (written >= out_capacity) return 0;
      out[written++] = in[i];
      if (++code != 0xFF) continue;
      if (i + 1 == size) break;  // a full block ends the input: no further code byte
    }
    // A zero, or a full block of 254 with more to come: close the block, open the next.
    out[code_at] = static_cast<std::uint8_t>(code);
    if (written >= out_capacity) return 0;
    code_at = written++;
    code = 1;
  }
  out[code_at] = static_cast<std::uint8_t>(code);
  return written;
}

}  // namespace

std::size_t cobsEncode(const std::uint8_t* in, std::size_t size, std::uint8_t* out, std::size_t out_capacity) {
  if (out_capacity >= cobsMaxEncodedSize(size)) return cobsEncodeRoomy(in, size, out);
  return cobsEncodeChecked(in, size, out, out_capacity);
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

bool isMessageType(std::uint8_t value) { return value >= 1 && value <= kMaxMessageType; }

namespace detail {

std::size_t encodeFrameUnchecked(const FrameHeader& header, const std::uint8_t* payload, std::size_t payload_size,
                                 std::uint8_t* out, std::size_t out_capacity) {
  const std::size_t frame_size = kFrameHeaderSize + payload_size + kFrameTrailerSize;
  const std::size_t encoded_max = cobsMaxEncodedSize(frame_size);
  if (out == nullptr || out_capacity < encoded_max + 1) return 0;
  // The plain frame goes to the end of the room, as far in as the code bytes can take, and is
  // encoded forwards onto itself: no second frame-sized buffer on the microcontroller's stack.
  std::uint8_t* const frame = out + (encoded_max - frame_size);
  frame[0] = kLinkVersion;
  frame[1] = static_cast<std::uint8_t>(header.type);
  writeLe16(frame + 2, header.sequence);
  writeLe32(frame + 4, header.boot_id);
  if (payload_size > 0) std::memcpy(frame + kFrameHeaderSize, payload, payload_size);
  const std::size_t body = kFrameHeaderSize + payload_size;
  writeLe32(frame + body, crc32(frame, body));
  const std::size_t encoded = cobsEncode(frame, frame_size, out, encoded_max);
  if (encoded == 0) return 0;  // not reached: encoded_max always suffices
  out[encoded] = 0x00;
  return encoded + 1;
}

}  // namespace detail

}  // namespace doggy::fw
