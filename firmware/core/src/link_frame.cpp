#include "doggy/fw/link_frame.hpp"

#include <cstring>

namespace doggy::fw {

std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc) {
  return ~detail::crc32Register(~crc, data, size);
}

namespace detail {

std::uint32_t crc32Register(std::uint32_t reg, const std::uint8_t* data, std::size_t size) {
  // Word by word with a pointer and the four slice tables in registers: each table look-up is
  // one load with the byte as a scaled index.
  const std::uint32_t* const t0 = kCrc32Table.entry[0];
  const std::uint32_t* const t1 = kCrc32Table.entry[1];
  const std::uint32_t* const t2 = kCrc32Table.entry[2];
  const std::uint32_t* const t3 = kCrc32Table.entry[3];
  const std::uint8_t* read = data;
  const std::uint8_t* const words_end = data + (size & ~static_cast<std::size_t>(3));
  while (read != words_end) {
    const std::uint32_t x = reg ^ readLe32(read);
    reg = t3[x & 0xFFU] ^ t2[(x >> 8) & 0xFFU] ^ t1[(x >> 16) & 0xFFU] ^ t0[x >> 24];
    read += 4;
  }
  for (const std::uint8_t* const end = data + size; read != end; ++read) reg = crc32Step(reg, *read);
  return reg;
}

std::size_t copyNonZeroWordsWithCrc(const std::uint8_t* in, std::uint8_t* out, std::size_t words, std::uint32_t& reg) {
  const std::uint32_t* const t0 = kCrc32Table.entry[0];
  const std::uint32_t* const t1 = kCrc32Table.entry[1];
  const std::uint32_t* const t2 = kCrc32Table.entry[2];
  const std::uint32_t* const t3 = kCrc32Table.entry[3];
  std::uint32_t crc = reg;
  const std::uint8_t* read = in;
  const std::uint8_t* const stop = in + 4 * words;
  std::uint8_t* write = out;
  while (read != stop) {
    const std::uint32_t word = readLe32(read);
    if (hasZeroByte(word)) break;
    writeLe32(write, word);
    const std::uint32_t x = crc ^ word;
    crc = t3[x & 0xFFU] ^ t2[(x >> 8) & 0xFFU] ^ t1[(x >> 16) & 0xFFU] ^ t0[x >> 24];
    read += 4;
    write += 4;
  }
  reg = crc;
  return static_cast<std::size_t>(read - in) / 4;
}

std::size_t decodeZeroCodeWordsWithCrc(const std::uint8_t* in, std::uint8_t* out, std::size_t words, std::uint32_t& reg) {
  const std::uint32_t* const t0 = kCrc32Table.entry[0];
  const std::uint32_t* const t1 = kCrc32Table.entry[1];
  const std::uint32_t* const t2 = kCrc32Table.entry[2];
  const std::uint32_t* const t3 = kCrc32Table.entry[3];
  std::uint32_t crc = reg;
  const std::uint8_t* read = in;
  const std::uint8_t* const stop = in + 4 * words;
  std::uint8_t* write = out;
  while (read != stop && readLe32(read) == 0x01010101U) {
    writeLe32(write, 0U);
    crc = t3[crc & 0xFFU] ^ t2[(crc >> 8) & 0xFFU] ^ t1[(crc >> 16) & 0xFFU] ^ t0[crc >> 24];  // crc32Word(crc, 0)
    read += 4;
    write += 4;
  }
  reg = crc;
  return static_cast<std::size_t>(read - in) / 4;
}

}  // namespace detail

namespace {

// Two forms of the same COBS encoder. Both write each output byte at or before the input byte it
// came from when `in` starts size / 254 + 1 bytes into `out`, so encodeFrame can encode in place.

// With room for the largest encoding (the case of every frame): a block at a time, copying the
// run of non-zero bytes with pointers in registers, a word at a time where it can, and zero words
// four bytes at a time (measured on the Cortex-M4 in QEMU: about 3 instructions per non-zero
// byte, 10 to 30 per isolated zero byte, 2 per byte of a zero word).
std::size_t cobsEncodeRoomy(const std::uint8_t* in, std::size_t size, std::uint8_t* out) {
  const std::uint8_t* read = in;
  const std::uint8_t* const in_end = in + size;
  std::uint8_t* write = out;
  for (;;) {
    std::uint8_t* code_at = write++;
    // Zeros right away: empty blocks, the commonest in a payload of small integers (STATE's
    // counters are mostly zero words). Four at a time: each zero closes an empty block (code
    // 0x01) and opens the next. The word is loaded before its four bytes are overwritten (three
    // codes and the room of the next), so encoding in place stays correct (write never passes
    // read).
    while (in_end - read >= 4 && detail::readLe32(read) == 0U) {
      *code_at = 0x01;
      detail::writeLe32(write, 0x01010101U);  // the fourth byte is the next code's room, set below
      code_at = write + 3;
      write += 4;
      read += 4;
    }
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
  if (payload_size > 0 && payload != frame + kFrameHeaderSize) std::memcpy(frame + kFrameHeaderSize, payload, payload_size);
  const std::size_t body = kFrameHeaderSize + payload_size;
  writeLe32(frame + body, crc32(frame, body));
  const std::size_t encoded = cobsEncode(frame, frame_size, out, encoded_max);
  if (encoded == 0) return 0;  // not reached: encoded_max always suffices
  out[encoded] = 0x00;
  return encoded + 1;
}

}  // namespace detail

}  // namespace doggy::fw
