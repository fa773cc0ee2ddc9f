// The receive path of the link — FrameDecoder, SequenceFilter, decodePayload — against a noisy
// and misbehaving sender, two million frames in all (docs/link-protocol.md, "Receiving"): bits
// flipped, bytes dropped and inserted, frames cut short (with and without the delimiter), bursts
// of line noise longer than the decoder, frames duplicated, old frames replayed, forged frames
// with stale sequence numbers, and the sender restarting with a new boot id.
//
// What must hold, checked frame by frame against what the sender sent:
//  - every accepted frame is authentic: its header and payload are byte for byte those of a
//    frame the sender built (so no damaged or forged frame got through);
//  - every accepted frame is newer than the last accepted of its type in that boot (so no
//    duplicate, replay or stale frame got through);
//  - every undamaged frame that follows an intact delimiter is accepted: a byte error costs at
//    most the frame it hits and, when it destroys that frame's delimiter, the next one.
//
// Under AddressSanitizer (the asan preset, a Debug build) the frame count is divided by 5 to
// keep the run short; the checks are the same.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "support/link_random.hpp"

#if defined(__SANITIZE_ADDRESS__)
#define DOGGY_LINK_TEST_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define DOGGY_LINK_TEST_ASAN 1
#endif
#endif
#ifndef DOGGY_LINK_TEST_ASAN
#define DOGGY_LINK_TEST_ASAN 0
#endif

namespace {

using namespace doggy::fw;
using doggy::test::SplitMix64;
using Bytes = std::vector<std::uint8_t>;

constexpr std::size_t kCapacity = 2048;  // the firmware's decoder (Firmware::kMaxPayload)
using Decoder = FrameDecoder<kCapacity>;
constexpr int kSlowdown = DOGGY_LINK_TEST_ASAN ? 5 : 1;
constexpr std::size_t kTypeSlots = kMaxMessageType + 1;

/// The PC in one boot: one sequence counter per message type, and every frame it ever built
/// reproducible from (boot seed, type, index) — so the checker compares with what was sent
/// without storing it.
struct Sender {
  std::uint32_t boot_id = 0;
  std::uint64_t seed = 0;
  std::array<std::uint16_t, kTypeSlots> first_sequence{};
  std::array<std::uint64_t, kTypeSlots> sent{};  ///< frames built per type (authentic ones)

  std::uint16_t sequenceOf(MessageType type, std::uint64_t index) const {
    return static_cast<std::uint16_t>(first_sequence[static_cast<std::size_t>(type)] + index);
  }
  /// The payload of frame `index` of `type`.
  std::size_t payload(MessageType type, std::uint64_t index, std::uint8_t* out) const {
    SplitMix64 random(seed ^ (static_cast<std::uint64_t>(type) << 56) ^ (index * 0x9E3779B97F4A7C15ULL));
    return doggy::test::randomPayload(random, type, out, kGainsMaxPayloadSize);
  }
  /// The wire bytes of frame `index` of `type`.
  void wire(MessageType type, std::uint64_t index, Bytes& out) const {
    std::uint8_t body[kGainsMaxPayloadSize];
    const std::size_t size = payload(type, index, body);
    out.resize(maxEncodedFrameSize(size));
    const FrameHeader header{type, sequenceOf(type, index), boot_id};
    out.resize(encodeFrame<kCapacity>(header, body, size, out.data(), out.size()));
  }
};

Sender bootSender(SplitMix64& random) {
  Sender s;
  s.boot_id = random.u32();
  s.seed = random.next();
  for (auto& first : s.first_sequence) first = static_cast<std::uint16_t>(random.u32());
  return s;
}

/// A realistic mix: STATE and SENSORS often, GAINS at the camera rate's share, CONFIG rarely.
MessageType randomType(SplitMix64& random) {
  const std::uint32_t r = random.below(100);
  if (r < 30) return MessageType::kState;
  if (r < 50) return MessageType::kSensors;
  if (r < 65) return MessageType::kActuation;
  if (r < 80) return MessageType::kHeartbeat;
  if (r < 90) return MessageType::kMode;
  if (r < 98) return MessageType::kGains;
  return MessageType::kConfig;
}

struct Tally {
  std::uint64_t units = 0, originals = 0, duplicates = 0, replays = 0, forged_stale = 0, boots = 0;
  std::uint64_t flips = 0, drops = 0, inserts = 0, truncations = 0, noise_bursts = 0, noise_bytes = 0;
  std::uint64_t delimiters_destroyed = 0;
  std::uint64_t accepted = 0, refused_by_sequence = 0, refused_by_payload = 0;
  std::uint64_t clean_originals = 0, clean_originals_lost = 0;
  // Failures: must stay 0.
  std::uint64_t forged_or_corrupted_accepted = 0, stale_accepted = 0, clean_frames_lost_in_sync = 0;

  /// Error events: a burst of line noise counts as one.
  std::uint64_t byteErrors() const { return flips + drops + inserts + truncations + noise_bursts; }
};

class Channel {
 public:
  Channel(std::uint64_t seed, bool bytewise) : random_(seed), bytewise_(bytewise) { sender_ = bootSender(random_); }

  void run(std::uint64_t units) {
    constexpr std::size_t kBatch = 48;
    while (tally_.units < units) {
      buildBatch(kBatch);
      feedBatch();
      judgeBatch();
    }
  }
  const Tally& tally() const { return tally_; }
  const Decoder& decoder() const { return decoder_; }

 private:
  struct Original {
    MessageType type;
    std::uint64_t index;
    bool clean;        ///< undamaged
    bool must_arrive;  ///< undamaged and after an intact delimiter
    bool arrived;
  };

  void buildBatch(std::size_t count) {
    stream_.clear();
    originals_.clear();
    // The PC restarts between batches (so the checker knows every frame of a batch by the one
    // sender): a new boot id, new counters.
    if (random_.oneIn(20000 / static_cast<std::uint32_t>(count))) {
      sender_ = bootSender(random_);
      last_accepted_.fill(kNone);
      have_last_unit_ = false;  // a duplicate now would be another boot's frame
      ++tally_.boots;
    }
    for (std::size_t i = 0; i < count; ++i) buildUnit();
  }

  void buildUnit() {
    ++tally_.units;
    const std::uint32_t kind = random_.below(100);
    bool original = false;
    MessageType type = randomType(random_);
    const auto slot = static_cast<std::size_t>(type);
    if (kind < 5 && have_last_unit_) {  // the same frame again, byte for byte
      unit_ = last_unit_;
      ++tally_.duplicates;
    } else if (kind < 9 && sender_.sent[slot] > 1) {  // an older authentic frame of the boot
      const std::uint64_t back = 1 + random_.below(static_cast<std::uint32_t>(std::min<std::uint64_t>(sender_.sent[slot] - 1, 30000)));
      sender_.wire(type, sender_.sent[slot] - 1 - back, unit_);
      ++tally_.replays;
    } else if (kind < 13 && last_accepted_[slot] != kNone) {  // forged: new content, a stale number
      const std::uint64_t back = random_.below(30000);  // 0: the last accepted number itself
      const auto sequence = static_cast<std::uint16_t>(sender_.sequenceOf(type, last_accepted_[slot]) - back);
      std::uint8_t body[kGainsMaxPayloadSize];
      const std::size_t size = doggy::test::randomPayload(random_, type, body, sizeof body);
      unit_.resize(maxEncodedFrameSize(size));
      unit_.resize(encodeFrame<kCapacity>(FrameHeader{type, sequence, sender_.boot_id}, body, size, unit_.data(),
                                          unit_.size()));
      ++tally_.forged_stale;
    } else {
      sender_.wire(type, sender_.sent[slot]++, unit_);
      original = true;
      ++tally_.originals;
    }
    last_unit_ = unit_;
    have_last_unit_ = true;

    const bool damaged = random_.oneIn(12) && damage();
    if (original) {
      const bool must_arrive = !damaged && previous_delimiter_intact_;
      originals_.push_back({type, sender_.sent[slot] - 1, !damaged, must_arrive, false});
      if (!damaged) ++tally_.clean_originals;
    }
    previous_delimiter_intact_ = !unit_.empty() && unit_.back() == 0x00;
    if (!previous_delimiter_intact_) ++tally_.delimiters_destroyed;
    stream_.insert(stream_.end(), unit_.begin(), unit_.end());
  }

  /// One to three byte errors in unit_ (the delimiter included). Returns true.
  bool damage() {
    const std::uint32_t events = 1 + random_.below(3);
    for (std::uint32_t e = 0; e < events && !unit_.empty(); ++e) {
      const std::uint32_t what = random_.below(100);
      const auto at = static_cast<std::ptrdiff_t>(random_.below(static_cast<std::uint32_t>(unit_.size())));
      if (what < 35) {
        unit_[static_cast<std::size_t>(at)] ^= static_cast<std::uint8_t>(1U << random_.below(8));
        ++tally_.flips;
      } else if (what < 60) {
        unit_.erase(unit_.begin() + at);
        ++tally_.drops;
      } else if (what < 85) {
        // Before the delimiter: a byte after it would belong to the next frame.
        const auto before = static_cast<std::ptrdiff_t>(random_.below(static_cast<std::uint32_t>(unit_.size())));
        unit_.insert(unit_.begin() + before, random_.u8());
        ++tally_.inserts;
      } else if (what < 98) {
        // Cut short: the sender stopped mid-frame; half the time it still ends the frame with a
        // delimiter (an abort), half the time the delimiter is lost too.
        unit_.resize(static_cast<std::size_t>(at));
        if (random_.oneIn(2)) unit_.push_back(0x00);
        ++tally_.truncations;
      } else {
        // Line noise longer than the decoder's capacity (no zeros: one long non-frame).
        const std::size_t length = kCapacity + 100 + random_.below(3000);
        Bytes noise(length);
        for (auto& b : noise) b = static_cast<std::uint8_t>(1 + random_.below(255));
        unit_.insert(unit_.begin() + at, noise.begin(), noise.end());
        ++tally_.noise_bursts;
        tally_.noise_bytes += length;
      }
    }
    return true;
  }

  void feedBatch() {
    if (bytewise_) {
      for (const std::uint8_t b : stream_) onResult(decoder_.push(b));
      return;
    }
    std::size_t at = 0;
    while (at < stream_.size()) {
      std::size_t chunk = std::min<std::size_t>(1 + random_.below(3000), stream_.size() - at);
      while (chunk > 0) {
        Decoder::Result result;
        const std::size_t n = decoder_.push(stream_.data() + at, chunk, result);
        at += n;
        chunk -= n;
        onResult(result);
      }
    }
  }

  void onResult(Decoder::Result result) {
    if (result != Decoder::Result::kFrame) return;
    const FrameHeader& header = decoder_.header();
    if (filter_.check(header) == SequenceFilter::Verdict::kStale) {
      ++tally_.refused_by_sequence;
      return;
    }
    ++tally_.accepted;
    // Which authentic frame is it? The most recent one of its type with this sequence number.
    const auto slot = static_cast<std::size_t>(header.type);
    const std::uint64_t sent = sender_.sent[slot];
    const std::uint16_t newest = sender_.sequenceOf(header.type, sent - 1);
    const auto back = static_cast<std::uint16_t>(newest - header.sequence);
    if (header.boot_id != sender_.boot_id || sent == 0 || back >= sent) {
      ++tally_.forged_or_corrupted_accepted;
      return;
    }
    const std::uint64_t index = sent - 1 - back;
    std::uint8_t expected[kGainsMaxPayloadSize];
    const std::size_t size = sender_.payload(header.type, index, expected);
    if (size != decoder_.payloadSize() || !std::equal(expected, expected + size, decoder_.payload())) {
      ++tally_.forged_or_corrupted_accepted;
      return;
    }
    if (last_accepted_[slot] != kNone && index <= last_accepted_[slot]) {
      ++tally_.stale_accepted;
      return;
    }
    last_accepted_[slot] = index;
    if (!decodes(header.type)) ++tally_.refused_by_payload;  // authentic, so never
    for (Original& o : originals_) {
      if (o.type == header.type && o.index == index) o.arrived = true;
    }
  }

  bool decodes(MessageType type) {
    const std::uint8_t* p = decoder_.payload();
    const std::size_t n = decoder_.payloadSize();
    switch (type) {
      case MessageType::kState: return decodePayload(p, n, state_);
      case MessageType::kGains: return decodePayload(p, n, gains_);
      case MessageType::kMode: return decodePayload(p, n, mode_);
      case MessageType::kHeartbeat: return decodePayload(p, n, heartbeat_);
      case MessageType::kSensors: return decodePayload(p, n, sensors_);
      case MessageType::kActuation: return decodePayload(p, n, actuation_);
      case MessageType::kConfig: return decodePayload(p, n, config_);
    }
    return false;
  }

  void judgeBatch() {
    for (const Original& o : originals_) {
      if (o.arrived) continue;
      if (o.clean) ++tally_.clean_originals_lost;
      if (o.must_arrive) ++tally_.clean_frames_lost_in_sync;
    }
  }

  static constexpr std::uint64_t kNone = ~std::uint64_t{0};

  SplitMix64 random_;
  bool bytewise_;
  Sender sender_;
  Decoder decoder_;
  SequenceFilter filter_;
  std::array<std::uint64_t, kTypeSlots> last_accepted_ = [] {
    std::array<std::uint64_t, kTypeSlots> a{};
    a.fill(kNone);
    return a;
  }();
  Bytes stream_, unit_, last_unit_;
  bool have_last_unit_ = false;
  bool previous_delimiter_intact_ = true;
  std::vector<Original> originals_;
  Tally tally_;
  GainsMessage gains_{};
  StateMessage state_{};
  ModeMessage mode_{};
  HeartbeatMessage heartbeat_{};
  SensorsMessage sensors_{};
  ActuationMessage actuation_{};
  FirmwareConfig config_{};
};

void runAndCheck(std::uint64_t seed, bool bytewise, std::uint64_t units) {
  Channel channel(seed, bytewise);
  channel.run(units);
  const Tally& t = channel.tally();
  const Decoder& d = channel.decoder();
  std::printf("%s: %llu frames (%llu original, %llu duplicated, %llu replayed, %llu forged stale, %llu boots)\n",
              bytewise ? "byte at a time" : "in chunks", static_cast<unsigned long long>(t.units),
              static_cast<unsigned long long>(t.originals), static_cast<unsigned long long>(t.duplicates),
              static_cast<unsigned long long>(t.replays), static_cast<unsigned long long>(t.forged_stale),
              static_cast<unsigned long long>(t.boots));
  std::printf("  byte errors %llu (%llu flips, %llu drops, %llu inserts, %llu truncations, %llu noise bursts of %llu bytes), "
              "%llu delimiters destroyed\n",
              static_cast<unsigned long long>(t.byteErrors()), static_cast<unsigned long long>(t.flips),
              static_cast<unsigned long long>(t.drops), static_cast<unsigned long long>(t.inserts),
              static_cast<unsigned long long>(t.truncations), static_cast<unsigned long long>(t.noise_bursts),
              static_cast<unsigned long long>(t.noise_bytes), static_cast<unsigned long long>(t.delimiters_destroyed));
  std::printf("  decoder: %u accepted; rejected cobs %u, too short %u, too long %u, crc %u, version %u, type %u; "
              "sequence filter refused %llu\n",
              d.framesAccepted(), d.framesRejected(FrameError::kCobs), d.framesRejected(FrameError::kTooShort),
              d.framesRejected(FrameError::kTooLong), d.framesRejected(FrameError::kCrc),
              d.framesRejected(FrameError::kVersion), d.framesRejected(FrameError::kType),
              static_cast<unsigned long long>(t.refused_by_sequence));
  std::printf("  clean frames lost %llu of %llu (%.4f per byte error)\n",
              static_cast<unsigned long long>(t.clean_originals_lost), static_cast<unsigned long long>(t.clean_originals),
              static_cast<double>(t.clean_originals_lost) / static_cast<double>(t.byteErrors()));

  // The guarantees.
  EXPECT_EQ(t.forged_or_corrupted_accepted, 0u) << "a damaged or forged frame was accepted";
  EXPECT_EQ(t.stale_accepted, 0u) << "a duplicate, replayed or stale frame was accepted";
  EXPECT_EQ(t.clean_frames_lost_in_sync, 0u) << "an undamaged frame after an intact delimiter was lost";
  EXPECT_EQ(t.refused_by_payload, 0u) << "an authentic payload did not decode";
  // At most one good frame lost per byte error — in fact per destroyed delimiter.
  EXPECT_LE(t.clean_originals_lost, t.delimiters_destroyed);
  EXPECT_LE(t.clean_originals_lost, t.byteErrors());

  // The run did exercise what it claims (so the checks above could have failed).
  const std::uint64_t expected_units = units;
  EXPECT_GE(t.units, expected_units);
  EXPECT_GT(t.duplicates, expected_units / 40);
  EXPECT_GT(t.replays, expected_units / 40);
  EXPECT_GT(t.forged_stale, expected_units / 40);
  EXPECT_GT(t.refused_by_sequence, (t.duplicates + t.replays + t.forged_stale) / 2);
  EXPECT_GT(t.byteErrors(), expected_units / 20);
  EXPECT_GT(t.delimiters_destroyed, expected_units / 200);
  EXPECT_GT(t.clean_originals_lost, 0u);  // destroyed delimiters did cost frames …
  EXPECT_GT(t.accepted, t.originals * 9 / 10);  // … but few
  EXPECT_GT(d.framesRejected(FrameError::kCobs), 0u);
  EXPECT_GT(d.framesRejected(FrameError::kCrc), 0u);
  EXPECT_GT(d.framesRejected(FrameError::kTooShort), 0u);
  if (units >= 100000) {
    EXPECT_GT(t.boots, 0u);
    EXPECT_GT(d.framesRejected(FrameError::kTooLong), 0u);
  }
}

// One million frames per feeding style (200 000 under AddressSanitizer).
constexpr std::uint64_t kUnits = 1000000 / kSlowdown;

TEST(LinkCorruption, NoDamagedOrStaleFrameIsAcceptedFedByteAtATime) { runAndCheck(0xD066'0001ULL, true, kUnits); }

TEST(LinkCorruption, NoDamagedOrStaleFrameIsAcceptedFedInChunks) { runAndCheck(0xD066'0002ULL, false, kUnits); }

}  // namespace
