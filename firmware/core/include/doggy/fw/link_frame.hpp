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

#include <cstddef>
#include <cstdint>

namespace doggy::fw {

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

/// Message types of the link (their payloads: docs/link-protocol.md).
enum class MessageType : std::uint8_t {
  kState = 1,      ///< MCU -> PC: estimated state, mode and counters
  kGains = 2,      ///< PC -> MCU: steps of the gain schedule
  kMode = 3,       ///< PC -> MCU: requested mode
  kHeartbeat = 4,  ///< both ways: liveness
  kSensors = 5,    ///< PC -> MCU, processor in the loop: simulated sensor readings
  kActuation = 6,  ///< MCU -> PC, processor in the loop: the commanded pwm
  kConfig = 7,     ///< PC -> MCU, in idle mode only: the robot model (firmware_config.hpp)
};
/// Whether `value` is one of MessageType's values.
bool isMessageType(std::uint8_t value);

inline constexpr std::uint8_t kLinkVersion = 1;
inline constexpr std::size_t kFrameHeaderSize = 8;   ///< version, type, sequence, boot id
inline constexpr std::size_t kFrameTrailerSize = 4;  ///< CRC-32

struct FrameHeader {
  MessageType type = MessageType::kHeartbeat;
  std::uint16_t sequence = 0;  ///< per sender and type of traffic, wraps at 65536
  std::uint32_t boot_id = 0;   ///< the sender's boot: a change means it restarted
};

/// The largest encoded frame (delimiter included) for a payload of `payload_size` bytes.
constexpr std::size_t maxEncodedFrameSize(std::size_t payload_size) {
  return cobsMaxEncodedSize(kFrameHeaderSize + payload_size + kFrameTrailerSize) + 1;
}

/// Builds a frame (header, payload, CRC), COBS-encodes it into `out` and appends the 0x00
/// delimiter. Returns the bytes written, or 0 if the payload exceeds `kMaxPayload` or
/// `out_capacity` is too small.
template <std::size_t kMaxPayload>
std::size_t encodeFrame(const FrameHeader& header, const std::uint8_t* payload, std::size_t payload_size,
                        std::uint8_t* out, std::size_t out_capacity);

/// Why a completed frame was not accepted (counted by FrameDecoder).
enum class FrameError : std::uint8_t {
  kNone = 0,
  kCobs,       ///< invalid byte stuffing (a lost or garbled byte)
  kTooShort,   ///< shorter than header and CRC
  kTooLong,    ///< more bytes than the decoder's capacity before a delimiter
  kCrc,        ///< CRC mismatch
  kVersion,    ///< another protocol version
  kType,       ///< unknown message type
};
inline constexpr std::size_t kFrameErrorCount = 7;

/// A stream decoder: feed it received bytes one at a time; it reports each completed frame.
/// `kMaxPayload` bounds the payload; longer input before a delimiter is dropped (kTooLong) and
/// decoding resumes after the next 0x00. Empty frames (two delimiters in a row, or line noise
/// of a lone 0x00) are ignored silently.
template <std::size_t kMaxPayload>
class FrameDecoder {
 public:
  static constexpr std::size_t kMaxFrame = kFrameHeaderSize + kMaxPayload + kFrameTrailerSize;
  static constexpr std::size_t kMaxEncoded = cobsMaxEncodedSize(kMaxFrame);

  enum class Result : std::uint8_t { kNeedMore, kFrame, kRejected };

  /// Consumes one byte. kFrame: header() and payload() describe the frame until the next push;
  /// kRejected: lastError() says why.
  Result push(std::uint8_t byte);

  const FrameHeader& header() const { return header_; }
  const std::uint8_t* payload() const { return decoded_ + kFrameHeaderSize; }
  std::size_t payloadSize() const { return payload_size_; }
  FrameError lastError() const { return last_error_; }

  std::uint32_t framesAccepted() const { return accepted_; }
  /// Frames rejected for `error` (kNone: 0).
  std::uint32_t framesRejected(FrameError error) const { return rejected_[static_cast<std::size_t>(error)]; }

 private:
  Result reject(FrameError error);

  std::uint8_t encoded_[kMaxEncoded] = {};
  std::uint8_t decoded_[kMaxFrame] = {};
  std::size_t encoded_size_ = 0;
  bool overflowed_ = false;
  FrameHeader header_;
  std::size_t payload_size_ = 0;
  FrameError last_error_ = FrameError::kNone;
  std::uint32_t accepted_ = 0;
  std::uint32_t rejected_[kFrameErrorCount] = {};
};

// --- implementation of the templates ------------------------------------------------------------

namespace detail {
void writeLe16(std::uint8_t* out, std::uint16_t value);
void writeLe32(std::uint8_t* out, std::uint32_t value);
std::uint16_t readLe16(const std::uint8_t* in);
std::uint32_t readLe32(const std::uint8_t* in);
}  // namespace detail

template <std::size_t kMaxPayload>
std::size_t encodeFrame(const FrameHeader& header, const std::uint8_t* payload, std::size_t payload_size,
                        std::uint8_t* out, std::size_t out_capacity) {
  if (payload_size > kMaxPayload || (payload_size > 0 && payload == nullptr)) return 0;
  std::uint8_t frame[kFrameHeaderSize + kMaxPayload + kFrameTrailerSize];
  frame[0] = kLinkVersion;
  frame[1] = static_cast<std::uint8_t>(header.type);
  detail::writeLe16(frame + 2, header.sequence);
  detail::writeLe32(frame + 4, header.boot_id);
  for (std::size_t i = 0; i < payload_size; ++i) frame[kFrameHeaderSize + i] = payload[i];
  const std::size_t body = kFrameHeaderSize + payload_size;
  detail::writeLe32(frame + body, crc32(frame, body));
  if (out_capacity < 1) return 0;
  const std::size_t encoded = cobsEncode(frame, body + kFrameTrailerSize, out, out_capacity - 1);
  if (encoded == 0) return 0;
  out[encoded] = 0x00;
  return encoded + 1;
}

template <std::size_t kMaxPayload>
typename FrameDecoder<kMaxPayload>::Result FrameDecoder<kMaxPayload>::reject(FrameError error) {
  last_error_ = error;
  ++rejected_[static_cast<std::size_t>(error)];
  return Result::kRejected;
}

template <std::size_t kMaxPayload>
typename FrameDecoder<kMaxPayload>::Result FrameDecoder<kMaxPayload>::push(std::uint8_t byte) {
  if (byte != 0x00) {
    if (encoded_size_ < kMaxEncoded) {
      encoded_[encoded_size_++] = byte;
    } else {
      overflowed_ = true;
    }
    return Result::kNeedMore;
  }
  // A delimiter: decode what came before it.
  const std::size_t size = encoded_size_;
  const bool overflowed = overflowed_;
  encoded_size_ = 0;
  overflowed_ = false;
  if (overflowed) return reject(FrameError::kTooLong);
  if (size == 0) return Result::kNeedMore;  // an empty frame: ignored
  const std::size_t decoded = cobsDecode(encoded_, size, decoded_, kMaxFrame);
  if (decoded == 0) return reject(FrameError::kCobs);
  if (decoded < kFrameHeaderSize + kFrameTrailerSize) return reject(FrameError::kTooShort);
  const std::size_t body = decoded - kFrameTrailerSize;
  if (crc32(decoded_, body) != detail::readLe32(decoded_ + body)) return reject(FrameError::kCrc);
  if (decoded_[0] != kLinkVersion) return reject(FrameError::kVersion);
  if (!isMessageType(decoded_[1])) return reject(FrameError::kType);
  header_.type = static_cast<MessageType>(decoded_[1]);
  header_.sequence = detail::readLe16(decoded_ + 2);
  header_.boot_id = detail::readLe32(decoded_ + 4);
  payload_size_ = body - kFrameHeaderSize;
  last_error_ = FrameError::kNone;
  ++accepted_;
  return Result::kFrame;
}

}  // namespace doggy::fw
