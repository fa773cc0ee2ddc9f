#pragma once
// The framing layer of the PC <-> microcontroller link (thesis §2.6: the PC sends feedback gains
// at 50 Hz, the microcontroller reports its state at 250 Hz). One source for the firmware and the
// host. Freestanding-friendly: no heap, no exceptions, no RTTI, fixed capacities.
//
// A frame on the wire (docs/link-protocol.md has the byte layout):
//
//   COBS( version u8 | type u8 | sequence u16 | boot_id u32 | payload … | crc32 u32 ) 0x00
//
// all integers little-endian, the CRC-32 (IEEE 802.3, reflected, the zlib/Ethernet CRC) over
// everything before it. Consistent-overhead byte stuffing (COBS, Cheshire & Baker 1999) removes
// every zero byte from the frame, so 0x00 marks frame ends only: a receiver that lost or garbled
// a byte discards at most the frame it was in (its CRC or COBS check fails) and is in step again
// at the next 0x00.
//
// The payloads of the message types are in link_messages.hpp.

#include <cstddef>
#include <cstdint>

namespace doggy::fw {

namespace detail {
/// The byte-wise CRC-32 table (reflected polynomial 0xEDB88320), generated at compile time: one
/// table step per byte (about 5 Cortex-M4 instructions) where a nibble table needs two. 1 KiB of
/// constants, in flash on the microcontroller.
struct Crc32Table {
  std::uint32_t entry[256];
};
constexpr Crc32Table makeCrc32Table() {
  Crc32Table table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t value = i;
    for (int bit = 0; bit < 8; ++bit) value = (value & 1U) != 0 ? (value >> 1) ^ 0xEDB88320U : value >> 1;
    table.entry[i] = value;
  }
  return table;
}
inline constexpr Crc32Table kCrc32Table = makeCrc32Table();

/// One byte into the CRC register (the register before the final XOR).
constexpr std::uint32_t crc32Step(std::uint32_t reg, std::uint8_t byte) {
  return (reg >> 8) ^ kCrc32Table.entry[(reg ^ byte) & 0xFFU];
}
/// Four bytes (`word`, the first byte in the low 8 bits: readLe32) into the CRC register: one XOR
/// for the four, then four table steps — about 3 instructions per byte on the Cortex-M4.
constexpr std::uint32_t crc32Word(std::uint32_t reg, std::uint32_t word) {
  reg ^= word;
  reg = (reg >> 8) ^ kCrc32Table.entry[reg & 0xFFU];
  reg = (reg >> 8) ^ kCrc32Table.entry[reg & 0xFFU];
  reg = (reg >> 8) ^ kCrc32Table.entry[reg & 0xFFU];
  return (reg >> 8) ^ kCrc32Table.entry[reg & 0xFFU];
}
/// Whether one of the four bytes of `word` is 0x00 (exact; the bit trick of Mycroft 1987).
constexpr bool hasZeroByte(std::uint32_t word) { return ((word - 0x01010101U) & ~word & 0x80808080U) != 0; }
/// The register after a frame body followed by its own CRC (little-endian): the CRC-32's
/// residue. A receiver that runs the register over the whole frame, trailer included, compares
/// with this instead of keeping the last four bytes aside; the two checks are equivalent (the
/// last 32 register steps are a bijection of the trailer).
inline constexpr std::uint32_t kCrc32Residue = 0xDEBB20E3U;
}  // namespace detail

/// CRC-32 (IEEE 802.3 polynomial 0x04C11DB7, reflected, initial value and final XOR 0xFFFFFFFF)
/// of `size` bytes; pass a previous result as `crc` to continue over several buffers.
/// crc32("123456789") = 0xCBF43926.
std::uint32_t crc32(const std::uint8_t* data, std::size_t size, std::uint32_t crc = 0);

/// The largest COBS encoding of `size` bytes (one code byte per started block of 254).
constexpr std::size_t cobsMaxEncodedSize(std::size_t size) { return size + size / 254 + 1; }

/// COBS-encodes `size` bytes into `out` (no zero byte in the result, no delimiter appended).
/// Returns the encoded size, or 0 if `out_capacity` is too small.
std::size_t cobsEncode(const std::uint8_t* in, std::size_t size, std::uint8_t* out, std::size_t out_capacity);

/// Decodes a COBS block (without its 0x00 delimiter) into `out`. Returns the decoded size, or 0
/// for an invalid block (a zero byte, a code running past the end) or too small a capacity.
/// The empty block decodes to nothing and returns 0 too: a frame is never empty.
std::size_t cobsDecode(const std::uint8_t* in, std::size_t size, std::uint8_t* out, std::size_t out_capacity);

/// Message types of the link (their payloads: link_messages.hpp, docs/link-protocol.md).
enum class MessageType : std::uint8_t {
  kState = 1,      ///< MCU -> PC: estimated state, mode and counters
  kGains = 2,      ///< PC -> MCU: steps of the gain schedule
  kMode = 3,       ///< PC -> MCU: requested mode
  kHeartbeat = 4,  ///< both ways: liveness
  kSensors = 5,    ///< PC -> MCU, processor in the loop: simulated sensor readings
  kActuation = 6,  ///< MCU -> PC, processor in the loop: the commanded pwm
  kConfig = 7,     ///< PC -> MCU, in idle mode only: the robot model (firmware_config.hpp)
};
/// The largest MessageType value (the types are 1 … kMaxMessageType).
inline constexpr std::uint8_t kMaxMessageType = 7;
/// Whether `value` is one of MessageType's values.
bool isMessageType(std::uint8_t value);

inline constexpr std::uint8_t kLinkVersion = 1;
inline constexpr std::size_t kFrameHeaderSize = 8;   ///< version, type, sequence, boot id
inline constexpr std::size_t kFrameTrailerSize = 4;  ///< CRC-32

struct FrameHeader {
  MessageType type = MessageType::kHeartbeat;
  /// The sender's counter for this message type (one counter per type), wraps at 65536; the
  /// receiver's SequenceFilter (link_messages.hpp) refuses repeated and older numbers.
  std::uint16_t sequence = 0;
  std::uint32_t boot_id = 0;  ///< the sender's boot: a change means it restarted
};

/// The largest encoded frame (delimiter included) for a payload of `payload_size` bytes.
constexpr std::size_t maxEncodedFrameSize(std::size_t payload_size) {
  return cobsMaxEncodedSize(kFrameHeaderSize + payload_size + kFrameTrailerSize) + 1;
}

/// Builds a frame (header, payload, CRC), COBS-encodes it into `out` and appends the 0x00
/// delimiter. Returns the bytes written, or 0 if the payload exceeds `kMaxPayload` or
/// `out_capacity` is less than maxEncodedFrameSize(payload_size). It needs no buffer besides
/// `out`: the frame is assembled at the end of that room and COBS-encoded in place. `payload`
/// must not overlap `out`.
template <std::size_t kMaxPayload>
std::size_t encodeFrame(const FrameHeader& header, const std::uint8_t* payload, std::size_t payload_size,
                        std::uint8_t* out, std::size_t out_capacity);

/// Why a completed frame was not accepted (counted by FrameDecoder).
enum class FrameError : std::uint8_t {
  kNone = 0,
  kCobs,       ///< invalid byte stuffing (a lost or garbled byte)
  kTooShort,   ///< shorter than header and CRC
  kTooLong,    ///< it decodes to more than the decoder's capacity before a delimiter
  kCrc,        ///< CRC mismatch
  kVersion,    ///< another protocol version
  kType,       ///< unknown message type
};
inline constexpr std::size_t kFrameErrorCount = 7;

/// A stream decoder: feed it received bytes; it reports each completed frame. `kMaxPayload`
/// bounds the payload; longer input before a delimiter is dropped (kTooLong) and decoding
/// resumes after the next 0x00. Empty frames (two delimiters in a row, or line noise of a lone
/// 0x00) are ignored silently.
///
/// The decoder works incrementally so that no single byte is expensive (the firmware's 250 Hz
/// step has a fixed instruction budget): each byte is un-stuffed and run through the CRC as it
/// arrives, straight into the frame buffer; there is no buffer of encoded bytes. The byte that
/// completes a frame costs only the final checks (length, CRC residue, version, type, header:
/// 80 instructions on the Cortex-M4), however long the frame.
template <std::size_t kMaxPayload>
class FrameDecoder {
 public:
  /// The frame buffer: header, payload and CRC (the decoder's only buffer).
  static constexpr std::size_t kMaxFrame = kFrameHeaderSize + kMaxPayload + kFrameTrailerSize;
  /// The longest COBS encoding of an acceptable frame (delimiter excluded).
  static constexpr std::size_t kMaxEncoded = cobsMaxEncodedSize(kMaxFrame);

  enum class Result : std::uint8_t { kNeedMore, kFrame, kRejected };

  /// Consumes one byte. kFrame: header() and payload() describe the frame until the next push;
  /// kRejected: lastError() says why.
  Result push(std::uint8_t byte);

  /// Consumes bytes of `data` up to and including the first one that completes (kFrame) or
  /// rejects (kRejected) a frame, and returns how many it consumed; `result` is that byte's
  /// result, or kNeedMore when all `size` bytes were consumed without either. The same decoder
  /// as push(byte) — the same frames, errors and counters for the same bytes, however they are
  /// split — but the data bytes inside a COBS block go through a tight loop with the state in
  /// registers, four at a time. Measured on the Cortex-M4 (QEMU, -icount): 6.7 instructions per
  /// byte in chunks of a few hundred bytes (7.9 in chunks of 64), against 29 for push(byte)
  /// called in a loop — so the board should hand over what arrived since the last sample in one
  /// call. Call it again with the rest:
  ///
  ///   while (size > 0) { n = decoder.push(data, size, result); data += n; size -= n; … }
  std::size_t push(const std::uint8_t* data, std::size_t size, Result& result);

  const FrameHeader& header() const { return header_; }
  const std::uint8_t* payload() const { return frame_ + kFrameHeaderSize; }
  std::size_t payloadSize() const { return payload_size_; }
  FrameError lastError() const { return last_error_; }

  std::uint32_t framesAccepted() const { return accepted_; }
  /// Frames rejected for `error` (kNone: 0).
  std::uint32_t framesRejected(FrameError error) const { return rejected_[static_cast<std::size_t>(error)]; }

 private:
  Result reject(FrameError error);
  Result finishFrame();
  void startBlock(std::uint8_t code);
  void store(std::uint8_t byte);

  std::uint8_t frame_[kMaxFrame] = {};  ///< the un-stuffed frame so far: header, payload, CRC
  std::size_t frame_size_ = 0;
  std::uint32_t crc_register_ = 0xFFFFFFFFU;  ///< over frame_[0, frame_size_)
  std::size_t block_remaining_ = 0;  ///< data bytes still due in the current COBS block (0: a code byte is next)
  bool zero_pending_ = false;        ///< the last block stands for a trailing 0x00 if another block follows
  bool overflowed_ = false;          ///< more than kMaxFrame bytes since the last delimiter
  FrameHeader header_;
  std::size_t payload_size_ = 0;
  FrameError last_error_ = FrameError::kNone;
  std::uint32_t accepted_ = 0;
  std::uint32_t rejected_[kFrameErrorCount] = {};
};

// --- implementation of the templates ------------------------------------------------------------

namespace detail {
inline void writeLe16(std::uint8_t* out, std::uint16_t value) {
  out[0] = static_cast<std::uint8_t>(value & 0xFFU);
  out[1] = static_cast<std::uint8_t>(value >> 8);
}
inline void writeLe32(std::uint8_t* out, std::uint32_t value) {
  out[0] = static_cast<std::uint8_t>(value & 0xFFU);
  out[1] = static_cast<std::uint8_t>((value >> 8) & 0xFFU);
  out[2] = static_cast<std::uint8_t>((value >> 16) & 0xFFU);
  out[3] = static_cast<std::uint8_t>(value >> 24);
}
inline std::uint16_t readLe16(const std::uint8_t* in) {
  return static_cast<std::uint16_t>(in[0] | (static_cast<std::uint16_t>(in[1]) << 8));
}
inline std::uint32_t readLe32(const std::uint8_t* in) {
  return static_cast<std::uint32_t>(in[0]) | (static_cast<std::uint32_t>(in[1]) << 8) |
         (static_cast<std::uint32_t>(in[2]) << 16) | (static_cast<std::uint32_t>(in[3]) << 24);
}
/// encodeFrame without the payload limit (link_frame.cpp).
std::size_t encodeFrameUnchecked(const FrameHeader& header, const std::uint8_t* payload, std::size_t payload_size,
                                 std::uint8_t* out, std::size_t out_capacity);
}  // namespace detail

template <std::size_t kMaxPayload>
std::size_t encodeFrame(const FrameHeader& header, const std::uint8_t* payload, std::size_t payload_size,
                        std::uint8_t* out, std::size_t out_capacity) {
  if (payload_size > kMaxPayload || (payload_size > 0 && payload == nullptr)) return 0;
  return detail::encodeFrameUnchecked(header, payload, payload_size, out, out_capacity);
}

template <std::size_t kMaxPayload>
typename FrameDecoder<kMaxPayload>::Result FrameDecoder<kMaxPayload>::reject(FrameError error) {
  last_error_ = error;
  ++rejected_[static_cast<std::size_t>(error)];
  return Result::kRejected;
}

template <std::size_t kMaxPayload>
void FrameDecoder<kMaxPayload>::store(std::uint8_t byte) {
  if (frame_size_ < kMaxFrame) {
    frame_[frame_size_++] = byte;
    crc_register_ = detail::crc32Step(crc_register_, byte);
  } else {
    overflowed_ = true;  // the bytes are dropped; the frame is rejected at its delimiter
  }
}

template <std::size_t kMaxPayload>
void FrameDecoder<kMaxPayload>::startBlock(std::uint8_t code) {
  // COBS: a code byte c opens a block of c − 1 data bytes; a block shorter than 254 data bytes
  // (c < 0xFF) stands for a 0x00 after its data unless it is the frame's last block — known
  // only when the next code byte (not the delimiter) arrives.
  if (zero_pending_) store(0x00);
  block_remaining_ = static_cast<std::size_t>(code) - 1;
  zero_pending_ = code != 0xFF;
}

template <std::size_t kMaxPayload>
typename FrameDecoder<kMaxPayload>::Result FrameDecoder<kMaxPayload>::finishFrame() {
  const bool empty = frame_size_ == 0 && block_remaining_ == 0 && !zero_pending_ && !overflowed_;
  const std::size_t size = frame_size_;
  const bool overflowed = overflowed_;
  const bool block_cut = block_remaining_ != 0;
  const std::uint32_t crc_register = crc_register_;
  frame_size_ = 0;
  crc_register_ = 0xFFFFFFFFU;
  block_remaining_ = 0;
  zero_pending_ = false;
  overflowed_ = false;
  if (empty) return Result::kNeedMore;  // two delimiters in a row: ignored
  if (overflowed) return reject(FrameError::kTooLong);
  if (block_cut || size == 0) return reject(FrameError::kCobs);  // a code ran past the delimiter
  if (size < kFrameHeaderSize + kFrameTrailerSize) return reject(FrameError::kTooShort);
  if (crc_register != detail::kCrc32Residue) return reject(FrameError::kCrc);
  if (frame_[0] != kLinkVersion) return reject(FrameError::kVersion);
  if (!isMessageType(frame_[1])) return reject(FrameError::kType);
  header_.type = static_cast<MessageType>(frame_[1]);
  header_.sequence = detail::readLe16(frame_ + 2);
  header_.boot_id = detail::readLe32(frame_ + 4);
  payload_size_ = size - kFrameHeaderSize - kFrameTrailerSize;
  last_error_ = FrameError::kNone;
  ++accepted_;
  return Result::kFrame;
}

template <std::size_t kMaxPayload>
typename FrameDecoder<kMaxPayload>::Result FrameDecoder<kMaxPayload>::push(std::uint8_t byte) {
  if (byte == 0x00) return finishFrame();
  if (block_remaining_ == 0) {
    startBlock(byte);
  } else {
    --block_remaining_;
    store(byte);
  }
  return Result::kNeedMore;
}

template <std::size_t kMaxPayload>
std::size_t FrameDecoder<kMaxPayload>::push(const std::uint8_t* data, std::size_t size, Result& result) {
  std::size_t consumed = 0;
  while (consumed < size) {
    // The data bytes of the current block that fit the buffer: copied and run through the CRC
    // with the state in locals. A zero among them is a delimiter and ends the run.
    std::size_t run = size - consumed;
    if (run > block_remaining_) run = block_remaining_;
    if (run > kMaxFrame - frame_size_) run = kMaxFrame - frame_size_;
    if (run > 0) {
      const std::uint8_t* in = data + consumed;
      std::uint8_t* out = frame_ + frame_size_;
      std::uint32_t crc_register = crc_register_;
      std::size_t i = 0;
      // Four bytes at a time while none is a delimiter (the loads and stores merge into one
      // unaligned word access each on the Cortex-M4: about 6 instructions per byte in all) …
      for (; i + 4 <= run; i += 4) {
        const std::uint32_t word = detail::readLe32(in + i);
        if (detail::hasZeroByte(word)) break;
        detail::writeLe32(out + i, word);
        crc_register = detail::crc32Word(crc_register, word);
      }
      // … then byte by byte up to the end of the run or the delimiter.
      for (; i < run; ++i) {
        const std::uint8_t byte = in[i];
        if (byte == 0x00) break;
        out[i] = byte;
        crc_register = detail::crc32Step(crc_register, byte);
      }
      crc_register_ = crc_register;
      frame_size_ += i;
      block_remaining_ -= i;
      consumed += i;
      if (consumed == size) break;
    }
    // A code byte, a delimiter, or a byte past the capacity: the one-byte path.
    const Result one = push(data[consumed++]);
    if (one != Result::kNeedMore) {
      result = one;
      return consumed;
    }
  }
  result = Result::kNeedMore;
  return consumed;
}

}  // namespace doggy::fw
