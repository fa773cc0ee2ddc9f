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
/// The CRC-32 tables for slicing by four (reflected polynomial 0xEDB88320; Kounavis & Berry
/// 2005), generated at compile time: entry[0] is the byte-wise table, entry[k][b] the register
/// after byte b followed by k zero bytes. A word of four bytes then costs four independent table
/// look-ups instead of four dependent byte steps: about 3 Cortex-M4 instructions per byte
/// (extract, load, XOR). 4 KiB of constants, in flash on the microcontroller.
struct Crc32Table {
  std::uint32_t entry[4][256];
};
constexpr Crc32Table makeCrc32Table() {
  Crc32Table table{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t value = i;
    for (int bit = 0; bit < 8; ++bit) value = (value & 1U) != 0 ? (value >> 1) ^ 0xEDB88320U : value >> 1;
    table.entry[0][i] = value;
  }
  for (int k = 1; k < 4; ++k) {
    for (std::uint32_t i = 0; i < 256; ++i) {
      const std::uint32_t previous = table.entry[k - 1][i];
      table.entry[k][i] = (previous >> 8) ^ table.entry[0][previous & 0xFFU];
    }
  }
  return table;
}
inline constexpr Crc32Table kCrc32Table = makeCrc32Table();

/// One byte into the CRC register (the register before the final XOR).
constexpr std::uint32_t crc32Step(std::uint32_t reg, std::uint8_t byte) {
  return (reg >> 8) ^ kCrc32Table.entry[0][(reg ^ byte) & 0xFFU];
}
/// Four bytes (`word`, the first byte in the low 8 bits: readLe32) into the CRC register: one XOR
/// for the four, then one look-up per byte in its slice (the byte at position p still passes
/// 3 − p bytes' worth of shifts).
constexpr std::uint32_t crc32Word(std::uint32_t reg, std::uint32_t word) {
  reg ^= word;
  return kCrc32Table.entry[3][reg & 0xFFU] ^ kCrc32Table.entry[2][(reg >> 8) & 0xFFU] ^
         kCrc32Table.entry[1][(reg >> 16) & 0xFFU] ^ kCrc32Table.entry[0][reg >> 24];
}
/// The CRC register after running `size` bytes through it (no initial or final inversion; crc32()
/// is ~crc32Register(~crc, …)). Word by word through the slices: about 15 Cortex-M4 instructions
/// per four bytes.
std::uint32_t crc32Register(std::uint32_t reg, const std::uint8_t* data, std::size_t size);
/// The decoder's word loops (link_frame.cpp), out of line so that they get all the registers,
/// each running what it writes through the CRC register `reg` as it goes (about 19 Cortex-M4
/// instructions per four bytes). copyNonZeroWordsWithCrc copies whole words of four bytes from
/// `in` to `out` as long as none of their bytes is 0x00, at most `words`, and returns how many;
/// decodeZeroCodeWordsWithCrc consumes whole words 0x01010101 of `in` (runs of 0x01 code bytes
/// while a block's zero is pending: each one a 0x00 of the frame; the zero policy's payload is
/// nothing else), at most `words`, writes four zeros to `out` for each and returns how many.
std::size_t copyNonZeroWordsWithCrc(const std::uint8_t* in, std::uint8_t* out, std::size_t words, std::uint32_t& reg);
std::size_t decodeZeroCodeWordsWithCrc(const std::uint8_t* in, std::uint8_t* out, std::size_t words, std::uint32_t& reg);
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

/// Where encodeFrame assembles the payload inside `out`: a sender may write the payload there
/// itself (then pass out + framePayloadOffset(payload_size) as `payload`) and save the copy.
constexpr std::size_t framePayloadOffset(std::size_t payload_size) {
  return cobsMaxEncodedSize(kFrameHeaderSize + payload_size + kFrameTrailerSize) -
         (kFrameHeaderSize + payload_size + kFrameTrailerSize) + kFrameHeaderSize;
}

/// Builds a frame (header, payload, CRC), COBS-encodes it into `out` and appends the 0x00
/// delimiter. Returns the bytes written, or 0 if the payload exceeds `kMaxPayload` or
/// `out_capacity` is less than maxEncodedFrameSize(payload_size). It needs no buffer besides
/// `out`: the frame is assembled at the end of that room and COBS-encoded in place. `payload`
/// must not overlap `out`, unless it is exactly out + framePayloadOffset(payload_size) (written
/// in place: nothing is copied).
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
  /// split — but the data bytes inside a COBS block and the runs of 0x01 code bytes go through
  /// tight loops with the state in registers, four bytes at a time. Measured on the Cortex-M4
  /// (QEMU, -icount, doggy_fw_bench): a 10-step GAINS frame (2064 bytes on the wire) costs 6.1
  /// instructions per byte with dense gains, 4.8 for the zero policy (all zeros) and 15 for gains
  /// holding the rest pose (two thirds of the floats zero: short COBS blocks), a CONFIG frame 13,
  /// against about 29 for push(byte) called in a loop — so the board should hand over what
  /// arrived since the last sample in one call. Call it again with the rest:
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
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
  // The word as it is in memory: one (unaligned) store on the Cortex-M4. GCC merges the four
  // byte stores below only where it knows the address aligned, and most of STATE's words sit at
  // offsets 6 + 4k: six instructions more a word, STATE's payload 330 instead of 115
  // (docs/firmware.md, "Counting instructions").
  __builtin_memcpy(out, &value, sizeof value);
#else
  out[0] = static_cast<std::uint8_t>(value & 0xFFU);
  out[1] = static_cast<std::uint8_t>((value >> 8) & 0xFFU);
  out[2] = static_cast<std::uint8_t>((value >> 16) & 0xFFU);
  out[3] = static_cast<std::uint8_t>(value >> 24);
#endif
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

// One long function on purpose: the hot path of the link (docs/firmware.md's GAINS figures).
// Its state stays in registers across the word loops only while it is one function; split, each
// part would reload and store it.
template <std::size_t kMaxPayload>
std::size_t FrameDecoder<kMaxPayload>::push(const std::uint8_t* data, std::size_t size, Result& result) {
  // The decoder's state in locals (registers). Long runs — data bytes inside a block, runs of
  // 0x01 codes — go four bytes at a time through word loops that run the CRC as they copy.
  // Short blocks and code bytes go through byte loops without the CRC, which catches up a word
  // at a time (crc32Register) before the next word loop and when this call returns: a payload
  // with many zero floats, whose COBS blocks are a few bytes long, then costs about 15
  // instructions a byte instead of 20 with the CRC in the byte loops. Everything else —
  // a delimiter, a zero inside a block, a byte past the capacity — takes the one-byte path
  // push(byte), with the CRC caught up and the state written back first and read again after:
  // the same decoder as push(byte) byte by byte.
  const std::uint8_t* in = data;
  const std::uint8_t* const end = data + size;
  std::size_t frame_size = frame_size_;
  std::uint32_t crc_register = crc_register_;
  std::size_t crc_done = frame_size;  // frame_[0, crc_done) is in crc_register
  std::size_t block_remaining = block_remaining_;
  bool zero_pending = zero_pending_;
  while (in != end) {
    if (block_remaining > 0) {
      // The data bytes of the current block that fit the buffer, copied.
      auto run = static_cast<std::size_t>(end - in);
      if (run > block_remaining) run = block_remaining;
      if (run > kMaxFrame - frame_size) run = kMaxFrame - frame_size;
      std::uint8_t* const out = frame_ + frame_size;
      std::size_t i = 0;
      // Four bytes at a time while none is a delimiter (out of line, so only for runs long
      // enough to repay the call) …
      if (run >= 16) {
        crc_register = detail::crc32Register(crc_register, frame_ + crc_done, frame_size - crc_done);
        i = 4 * detail::copyNonZeroWordsWithCrc(in, out, run / 4, crc_register);
        crc_done = frame_size + i;
      }
      // … (short blocks: a nonzero float between zero floats is one of 4 or 5 bytes) four at a
      // time inline, without the CRC, which catches up later …
      for (; run - i >= 4; i += 4) {
        const std::uint32_t word = detail::readLe32(in + i);
        if (detail::hasZeroByte(word)) break;
        detail::writeLe32(out + i, word);
      }
      // … then byte by byte up to the end of the run or the delimiter.
      for (; i < run; ++i) {
        const std::uint8_t byte = in[i];
        if (byte == 0x00) break;
        out[i] = byte;
      }
      frame_size += i;
      block_remaining -= i;
      in += i;
      if (block_remaining == 0 || in == end) continue;
      // A zero inside the block (a delimiter: the frame is cut) or a full buffer: one-byte path.
    } else {
      // Code bytes, in a loop of their own: a payload with many zero floats has nearly as many
      // code bytes as data bytes. While a block's zero is pending, each code first adds that
      // 0x00 to the frame; a 0x01 code opens an empty block (its zero pending again), any other
      // code a block with data, which ends this loop.
      if (zero_pending && end - in >= 8 && detail::readLe32(in) == 0x01010101U &&
          detail::readLe32(in + 4) == 0x01010101U) {
        std::size_t words = static_cast<std::size_t>(end - in) / 4;
        if (words > (kMaxFrame - frame_size) / 4) words = (kMaxFrame - frame_size) / 4;
        crc_register = detail::crc32Register(crc_register, frame_ + crc_done, frame_size - crc_done);
        const std::size_t decoded = 4 * detail::decodeZeroCodeWordsWithCrc(in, frame_ + frame_size, words, crc_register);
        frame_size += decoded;
        crc_done = frame_size;
        in += decoded;
      }
      bool slow = false;
      for (;;) {
        // Shorter runs of 0x01 codes (a zero float or two between nonzero ones: 4–8 codes) up to
        // four at a time inline, without the CRC, which catches up later: the codes are the
        // word's low bytes equal to 0x01, counted as the trailing zero bytes of word ^ 0x01010101.
        // Four zeros are stored and as many counted (the rest lie past the frame and are
        // overwritten).
        // A run of eight or more goes back to the outer loop, whose word loop takes it with the
        // CRC (the zero policy's payload is one such run).
        bool long_run = false;
        while (zero_pending && end - in >= 4 && kMaxFrame - frame_size >= 4) {
          const std::uint32_t differs = detail::readLe32(in) ^ 0x01010101U;
          const std::size_t codes = differs == 0 ? 4 : static_cast<std::size_t>(__builtin_ctz(differs)) / 8;
          if (codes == 0) break;
          detail::writeLe32(frame_ + frame_size, 0U);
          frame_size += codes;
          in += codes;
          if (codes < 4) break;
          if (end - in >= 8 && detail::readLe32(in) == 0x01010101U && detail::readLe32(in + 4) == 0x01010101U) {
            long_run = true;
            break;
          }
        }
        if (long_run || in == end) break;
        const std::uint8_t code = *in;
        if (code == 0x00 || (zero_pending && frame_size >= kMaxFrame)) {
          slow = true;  // a delimiter, or the pending zero does not fit: the one-byte path
          break;
        }
        if (zero_pending) frame_[frame_size++] = 0x00;
        ++in;
        zero_pending = code != 0xFF;
        if (code == 0x01) continue;
        // A block of one to four data bytes (a nonzero float among zero ones) wholly in this
        // chunk: one word load, the zero test on its data bytes only, one word store (the bytes
        // past the block are written but not counted, and overwritten later); then on to the
        // codes that follow.
        const std::size_t block_data = static_cast<std::size_t>(code) - 1;
        if (block_data <= 4 && end - in >= 4 && kMaxFrame - frame_size >= 4) {
          const std::uint32_t word = detail::readLe32(in);
          const std::uint32_t outside = block_data == 4 ? 0U : 0xFFFFFFFFU << (8 * block_data);  // bytes not in the block
          if (!detail::hasZeroByte(word | outside)) {
            detail::writeLe32(frame_ + frame_size, word);
            frame_size += block_data;
            in += block_data;
            continue;
          }
        }
        block_remaining = block_data;  // a longer block: the data path
        break;
      }
      if (!slow) continue;
    }
    // The one-byte path: a delimiter, a zero inside a block, or a byte past the capacity.
    crc_register_ = detail::crc32Register(crc_register, frame_ + crc_done, frame_size - crc_done);
    frame_size_ = frame_size;
    block_remaining_ = block_remaining;
    zero_pending_ = zero_pending;
    const Result one = push(*in++);
    if (one != Result::kNeedMore) {
      result = one;
      return static_cast<std::size_t>(in - data);
    }
    frame_size = frame_size_;
    crc_register = crc_register_;
    crc_done = frame_size;
    block_remaining = block_remaining_;
    zero_pending = zero_pending_;
  }
  crc_register_ = detail::crc32Register(crc_register, frame_ + crc_done, frame_size - crc_done);
  frame_size_ = frame_size;
  block_remaining_ = block_remaining;
  zero_pending_ = zero_pending;
  result = Result::kNeedMore;
  return size;
}

}  // namespace doggy::fw
