// libFuzzer harness for the link's receive path (firmware/core: link_frame.hpp,
// link_messages.hpp), built by the fuzz preset and run by scripts/fuzz.sh. Every input is used
// three ways, each with an oracle that turns a wrong answer into a crash:
//
//  1. as a received byte stream: fed to one FrameDecoder byte by byte and to another in chunks
//     (sizes drawn from the input), which must report the same events; every accepted frame goes
//     through the SequenceFilter (checked against a plain reference model of its rules) and
//     through decodePayload of every type, and whatever decodes must re-encode to the same bytes;
//  2. as a payload: decodePayload of every type, with the same re-encoding check;
//  3. as frame contents (8 header bytes, then payload): encodeFrame, then decoding must give back
//     exactly that header and payload.
//
// AddressSanitizer and UndefinedBehaviorSanitizer instrument the harness and the firmware core,
// so an out-of-bounds access or undefined arithmetic anywhere on these paths is a crash too.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "doggy/fw/messages.hpp"

namespace {

using namespace doggy::fw;

constexpr std::size_t kCapacity = 2048;  // the firmware's decoder (Firmware::kMaxPayload)
using Decoder = FrameDecoder<kCapacity>;

void require(bool condition) {
  if (!condition) std::abort();
}

/// SequenceFilter's rules written out plainly, to check the filter against.
class ReferenceFilter {
 public:
  SequenceFilter::Verdict check(const FrameHeader& h) {
    const int type = static_cast<int>(h.type);
    if (type < 1 || type > kMaxMessageType) return SequenceFilter::Verdict::kStale;
    if (!in_session_ || h.boot_id != boot_id_) {
      in_session_ = true;
      boot_id_ = h.boot_id;
      for (long& l : last_) l = -1;
      last_[type] = h.sequence;
      return SequenceFilter::Verdict::kNewBoot;
    }
    if (last_[type] >= 0) {
      const long forward = (static_cast<long>(h.sequence) - last_[type] + 65536) % 65536;
      if (forward < 1 || forward > 32767) return SequenceFilter::Verdict::kStale;
    }
    last_[type] = h.sequence;
    return SequenceFilter::Verdict::kFresh;
  }

 private:
  bool in_session_ = false;
  std::uint32_t boot_id_ = 0;
  long last_[kMaxMessageType + 1] = {-1, -1, -1, -1, -1, -1, -1, -1};
};

/// If `payload` decodes as a Message, it must encode back to exactly the same bytes.
template <class Message>
void checkPayloadAs(const std::uint8_t* payload, std::size_t size) {
  Message message{};
  if (!decodePayload(payload, size, message)) return;
  std::uint8_t again[MessageTraits<Message>::kMaxPayloadSize];
  const std::size_t n = encodePayload(message, again, sizeof again);
  require(n == size);
  require(n == 0 || std::memcmp(again, payload, n) == 0);
}

void checkPayloadAsEveryType(const std::uint8_t* payload, std::size_t size) {
  checkPayloadAs<GainsMessage>(payload, size);
  checkPayloadAs<ModeMessage>(payload, size);
  checkPayloadAs<HeartbeatMessage>(payload, size);
  checkPayloadAs<SensorsMessage>(payload, size);
  checkPayloadAs<ActuationMessage>(payload, size);
  checkPayloadAs<StateMessage>(payload, size);
  checkPayloadAs<FirmwareConfig>(payload, size);
}

struct Event {
  Decoder::Result result;
  FrameError error;
};

void asStream(const std::uint8_t* data, std::size_t size) {
  // The one-byte decoder's events, in order, for the chunked decoder to match.
  // At most one event per input byte (each needs a delimiter).
  static constexpr std::size_t kMaxEvents = std::size_t{1} << 16;
  static Event events[kMaxEvents];  // scratch only: rewritten before it is read, for every input
  std::size_t event_count = 0;
  if (size > kMaxEvents) return;  // beyond any -max_len scripts/fuzz.sh uses

  Decoder bytewise;
  SequenceFilter filter;
  ReferenceFilter reference;
  for (std::size_t i = 0; i < size; ++i) {
    const Decoder::Result result = bytewise.push(data[i]);
    if (result == Decoder::Result::kNeedMore) continue;
    require(event_count < kMaxEvents);
    events[event_count++] = {result, bytewise.lastError()};
    if (result != Decoder::Result::kFrame) continue;
    require(bytewise.payloadSize() <= kCapacity);
    require(isMessageType(static_cast<std::uint8_t>(bytewise.header().type)));
    require(filter.check(bytewise.header()) == reference.check(bytewise.header()));
    checkPayloadAsEveryType(bytewise.payload(), bytewise.payloadSize());
  }

  Decoder chunked;
  std::size_t at = 0, seen = 0;
  while (at < size) {
    std::size_t chunk = 1 + data[at] % 97U;  // chunk sizes from the input itself
    if (chunk > size - at) chunk = size - at;
    while (chunk > 0) {
      Decoder::Result result;
      const std::size_t n = chunked.push(data + at, chunk, result);
      require(n >= 1 && n <= chunk);
      at += n;
      chunk -= n;
      if (result == Decoder::Result::kNeedMore) continue;
      require(seen < event_count);
      require(events[seen].result == result && events[seen].error == chunked.lastError());
      ++seen;
    }
  }
  require(seen == event_count);
  require(chunked.framesAccepted() == bytewise.framesAccepted());
  for (std::size_t e = 0; e < kFrameErrorCount; ++e) {
    require(chunked.framesRejected(static_cast<FrameError>(e)) == bytewise.framesRejected(static_cast<FrameError>(e)));
  }
}

void asFrameContents(const std::uint8_t* data, std::size_t size) {
  if (size < kFrameHeaderSize || !isMessageType(data[1])) return;
  const FrameHeader header{static_cast<MessageType>(data[1]), detail::readLe16(data + 2), detail::readLe32(data + 4)};
  const std::uint8_t* payload = data + kFrameHeaderSize;
  const std::size_t payload_size = size - kFrameHeaderSize;
  static std::uint8_t wire[maxEncodedFrameSize(kCapacity)];  // scratch, rewritten per input
  const std::size_t n = encodeFrame<kCapacity>(header, payload, payload_size, wire, sizeof wire);
  if (payload_size > kCapacity) {
    require(n == 0);
    return;
  }
  require(n >= kFrameHeaderSize + payload_size + kFrameTrailerSize + 2 && n <= maxEncodedFrameSize(payload_size));
  require(wire[n - 1] == 0x00);
  Decoder decoder;
  for (std::size_t i = 0; i + 1 < n; ++i) {
    require(wire[i] != 0x00);
    require(decoder.push(wire[i]) == Decoder::Result::kNeedMore);
  }
  require(decoder.push(wire[n - 1]) == Decoder::Result::kFrame);
  require(decoder.header().type == header.type && decoder.header().sequence == header.sequence &&
          decoder.header().boot_id == header.boot_id);
  require(decoder.payloadSize() == payload_size);
  require(payload_size == 0 || std::memcmp(decoder.payload(), payload, payload_size) == 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  asStream(data, size);
  checkPayloadAsEveryType(data, size);
  asFrameContents(data, size);
  return 0;
}
