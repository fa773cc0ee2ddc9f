#pragma once
// The message layer of the PC <-> microcontroller link (thesis §2.6, ch. 7): the byte layout of
// every message's payload (encodePayload / decodePayload per content type of messages.hpp and
// FirmwareConfig) and the receiver's freshness check (SequenceFilter). The frame around the
// payload is link_frame.hpp's; docs/link-protocol.md documents both, table by table.
//
// Payload rules: fields in struct order, arrays row-major, no padding; integers little-endian;
// floats IEEE-754 binary32, little-endian, copied bit for bit (memcpy, no type punning); enums as
// one byte. Freestanding-friendly: no heap, no exceptions, no RTTI.
//
// Decoding checks the form, not the values: a payload of the wrong size, a GAINS count above
// kMaxGainStepsPerFrame or an unknown enum value is refused, but non-finite floats (NaN, ±Inf)
// ARE accepted and arrive bit-exactly — the firmware itself detects them where it uses them and
// falls back (FallbackReason::kNonFinite), so one check covers link, computation and memory.

#include <cstddef>
#include <cstdint>

#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/messages.hpp"

namespace doggy::fw {

// --- payload sizes (bytes) ----------------------------------------------------------------------

inline constexpr std::size_t kGainStepPayloadSize = 4 * (kJoints + kJoints * kControlStates + kControlStates);  // 204
inline constexpr std::size_t kGainsHeaderPayloadSize = 4 + 1;  ///< first_sample u32, count u8
/// A GAINS payload of `count` steps.
constexpr std::size_t gainsPayloadSize(std::size_t count) {
  return kGainsHeaderPayloadSize + count * kGainStepPayloadSize;
}
/// A full GAINS payload (2·N_up = 10 steps): 2045 bytes.
inline constexpr std::size_t kGainsMaxPayloadSize = gainsPayloadSize(kMaxGainStepsPerFrame);
inline constexpr std::size_t kModePayloadSize = 1;
inline constexpr std::size_t kHeartbeatPayloadSize = 4;
inline constexpr std::size_t kSensorsPayloadSize = 4 + 4 * kJoints + 4 * 3 + 4 * 3;  // 40
inline constexpr std::size_t kActuationPayloadSize = 4 + 4 * kJoints + 4 * kJoints + 4 + 1 + 4;  // 37
inline constexpr std::size_t kFirmwareCountersPayloadSize = 4 * 17;                   // 68
inline constexpr std::size_t kStatePayloadSize =
    4 + 1 + 1 + 4 + 4 * kEstimatorStates + 4 * kJoints + 4 + kFirmwareCountersPayloadSize;  // 158
inline constexpr std::size_t kEstimatorConfigPayloadSize =
    4 * (kBearingLinkCoordinates * kBearingLinkCoordinates + 2 * kBearingLinkCoordinates + 2 * 9 + 2 * 3 +
         2 * kEstimatorStates + 5);  // 384
inline constexpr std::size_t kJointRangeGuardConfigPayloadSize = 4 * 4 * kJoints;  // 48
inline constexpr std::size_t kConfigPayloadSize = 4 * 7 + kEstimatorConfigPayloadSize +
                                                  4 * (kJoints * kControlStates + kControlStates + 1) +
                                                  kJointRangeGuardConfigPayloadSize + 4 + 1;  // 661

/// The message type and the largest payload of each content type.
template <class Message>
struct MessageTraits;
template <>
struct MessageTraits<GainsMessage> {
  static constexpr MessageType kType = MessageType::kGains;
  static constexpr std::size_t kMaxPayloadSize = kGainsMaxPayloadSize;
};
template <>
struct MessageTraits<ModeMessage> {
  static constexpr MessageType kType = MessageType::kMode;
  static constexpr std::size_t kMaxPayloadSize = kModePayloadSize;
};
template <>
struct MessageTraits<HeartbeatMessage> {
  static constexpr MessageType kType = MessageType::kHeartbeat;
  static constexpr std::size_t kMaxPayloadSize = kHeartbeatPayloadSize;
};
template <>
struct MessageTraits<SensorsMessage> {
  static constexpr MessageType kType = MessageType::kSensors;
  static constexpr std::size_t kMaxPayloadSize = kSensorsPayloadSize;
};
template <>
struct MessageTraits<ActuationMessage> {
  static constexpr MessageType kType = MessageType::kActuation;
  static constexpr std::size_t kMaxPayloadSize = kActuationPayloadSize;
};
template <>
struct MessageTraits<StateMessage> {
  static constexpr MessageType kType = MessageType::kState;
  static constexpr std::size_t kMaxPayloadSize = kStatePayloadSize;
};
template <>
struct MessageTraits<FirmwareConfig> {
  static constexpr MessageType kType = MessageType::kConfig;
  static constexpr std::size_t kMaxPayloadSize = kConfigPayloadSize;
};

// --- payload codecs -----------------------------------------------------------------------------
//
// encodePayload writes the payload and returns its size; 0 if `capacity` is too small or the
// message is one decodePayload would refuse (a GAINS count above kMaxGainStepsPerFrame, an
// unknown enum value) — the encoder never produces what the decoder rejects.
//
// decodePayload reads a payload of exactly `size` bytes; false (and `out` untouched) for a wrong
// size, a GAINS count above kMaxGainStepsPerFrame or an unknown enum value. Non-finite floats
// are accepted (see the top of this file). For GAINS only steps[0, count) are written.

std::size_t encodePayload(const GainsMessage& message, std::uint8_t* out, std::size_t capacity);
std::size_t encodePayload(const ModeMessage& message, std::uint8_t* out, std::size_t capacity);
std::size_t encodePayload(const HeartbeatMessage& message, std::uint8_t* out, std::size_t capacity);
std::size_t encodePayload(const SensorsMessage& message, std::uint8_t* out, std::size_t capacity);
std::size_t encodePayload(const ActuationMessage& message, std::uint8_t* out, std::size_t capacity);
std::size_t encodePayload(const StateMessage& message, std::uint8_t* out, std::size_t capacity);
std::size_t encodePayload(const FirmwareConfig& message, std::uint8_t* out, std::size_t capacity);

bool decodePayload(const std::uint8_t* in, std::size_t size, GainsMessage& out);
bool decodePayload(const std::uint8_t* in, std::size_t size, ModeMessage& out);
bool decodePayload(const std::uint8_t* in, std::size_t size, HeartbeatMessage& out);
bool decodePayload(const std::uint8_t* in, std::size_t size, SensorsMessage& out);
bool decodePayload(const std::uint8_t* in, std::size_t size, ActuationMessage& out);
bool decodePayload(const std::uint8_t* in, std::size_t size, StateMessage& out);
bool decodePayload(const std::uint8_t* in, std::size_t size, FirmwareConfig& out);

/// The GAINS payload in pieces, for a receiver that decodes the steps straight into its gain
/// schedule (Firmware: no GainsMessage copy). decodeGainsHeader checks the form as
/// decodePayload(…, GainsMessage&) does and reads first_sample and count; step i then starts at
/// in + gainStepOffset(i).
bool decodeGainsHeader(const std::uint8_t* in, std::size_t size, std::uint32_t& first_sample, std::uint8_t& count);
constexpr std::size_t gainStepOffset(std::size_t i) { return kGainsHeaderPayloadSize + i * kGainStepPayloadSize; }
/// Decodes one step's kGainStepPayloadSize bytes.
void decodeGainStep(const std::uint8_t* in, GainStep& out);
/// Whether every float of `count` encoded steps is finite, read from the bytes (no decode).
bool encodedGainStepsFinite(const std::uint8_t* in, std::size_t count);

/// Whether `value` is one of Mode's / FallbackReason's values (the decoders' enum checks).
bool isMode(std::uint8_t value);
bool isFallbackReason(std::uint8_t value);

/// Encodes `message` as the payload of a frame of type `type` and frames it (encodeFrame) into
/// `out`. Returns the bytes written (delimiter included), or 0 if `type` is not the message's
/// type (MessageTraits), the message cannot be encoded, its payload exceeds `kMaxPayload`, or
/// `capacity` is too small. Its only buffer is the payload's (MessageTraits::kMaxPayloadSize
/// bytes on the stack: 158 for STATE, 37 for ACTUATION).
template <std::size_t kMaxPayload, class Message>
std::size_t encodeMessageFrame(MessageType type, std::uint16_t sequence, std::uint32_t boot_id, const Message& message,
                               std::uint8_t* out, std::size_t capacity) {
  if (type != MessageTraits<Message>::kType) return 0;
  std::uint8_t payload[MessageTraits<Message>::kMaxPayloadSize];
  const std::size_t size = encodePayload(message, payload, sizeof payload);
  if (size == 0) return 0;
  const FrameHeader header{type, sequence, boot_id};
  return encodeFrame<kMaxPayload>(header, payload, size, out, capacity);
}

// --- freshness ----------------------------------------------------------------------------------

/// The receiver's freshness check for one peer's frames: refuses duplicates, replays and
/// anything older than what it already accepted, so a frame repeated by the link, or a late
/// frame overtaken by a newer one, never replaces newer data (e.g. older gain steps).
///
/// Rules (docs/link-protocol.md, "Sequence numbers and boots"):
///  - Sequence numbers count per message type: each sender keeps one 16-bit counter per type and
///    increments it for every frame of that type it sends. The filter tracks the last accepted
///    number per type.
///  - Numbers compare in serial-number arithmetic (RFC 1982): a frame is fresh iff
///    0 < (sequence − last) mod 2^16 < 2^15, so the counter may wrap 65535 → 0. The first frame of
///    a type in a session is fresh whatever its number.
///  - A boot id other than the session's starts a new session (kNewBoot: accepted, every type's
///    tracking reset). The first frame after construction or reset() is kNewBoot too.
///
/// Limitations: a replay of an older boot's frames is taken as a new boot (the filter keeps one
/// boot id, not a history) — the PC draws its boot id at random (32 bits), so an attack needs a
/// recorded stream; the CRC protects against noise, not malice. Within a boot, a frame older than
/// 2^15 numbers of its type (a recording of more than 32767 frames ago, e.g. 11 min of GAINS at
/// 50 Hz) compares as newer; and after 2^15 or more consecutive lost frames of one type the
/// sender's numbers look old until they pass the last accepted one (the firmware's link timeout
/// acts long before; reset() on timeout resynchronises at once).
class SequenceFilter {
 public:
  enum class Verdict : std::uint8_t {
    kFresh,    ///< newer than the last accepted of its type: accept
    kNewBoot,  ///< a new session of the peer (first contact or a restart): accept
    kStale,    ///< a duplicate, replay or older frame (or an unknown type): refuse
  };

  /// Classifies a frame and records it when kFresh or kNewBoot.
  Verdict check(const FrameHeader& header);

  /// Forgets the session: the next frame is kNewBoot.
  void reset();

 private:
  static constexpr std::size_t kSlots = static_cast<std::size_t>(kMaxMessageType) + 1;  // indexed by type

  bool in_session_ = false;
  std::uint32_t boot_id_ = 0;
  std::uint16_t last_sequence_[kSlots] = {};
  bool seen_[kSlots] = {};
};

}  // namespace doggy::fw
