// The link's framing layer (firmware/core/include/doggy/fw/link_frame.hpp): the CRC-32 against
// its published check value, COBS against the published examples and on random data, and the
// stream decoder's recovery from lost, flipped and excess bytes.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "doggy/fw/link_frame.hpp"

namespace {

using doggy::fw::FrameDecoder;
using doggy::fw::FrameError;
using doggy::fw::FrameHeader;
using doggy::fw::MessageType;
using Bytes = std::vector<std::uint8_t>;

constexpr std::size_t kPayload = 600;  // more than two COBS blocks
using Decoder = FrameDecoder<kPayload>;

Bytes encode(const Bytes& in) {
  Bytes out(doggy::fw::cobsMaxEncodedSize(in.size()));
  const std::size_t n = doggy::fw::cobsEncode(in.data(), in.size(), out.data(), out.size());
  out.resize(n);
  return out;
}

Bytes decode(const Bytes& in, std::size_t capacity = 2000) {
  Bytes out(capacity);
  const std::size_t n = doggy::fw::cobsDecode(in.data(), in.size(), out.data(), out.size());
  out.resize(n);
  return out;
}

Bytes range(std::uint8_t first, std::size_t count) {
  Bytes b(count);
  for (std::size_t i = 0; i < count; ++i) b[i] = static_cast<std::uint8_t>(first + i);
  return b;
}

TEST(LinkFrame, Crc32IsTheIeeeCrc) {
  const std::string check = "123456789";
  const auto* data = reinterpret_cast<const std::uint8_t*>(check.data());
  EXPECT_EQ(doggy::fw::crc32(data, check.size()), 0xCBF43926U);  // the CRC catalogue's check value
  EXPECT_EQ(doggy::fw::crc32(data, 0), 0x00000000U);
  // Continued over two buffers it equals one pass.
  EXPECT_EQ(doggy::fw::crc32(data + 4, 5, doggy::fw::crc32(data, 4)), 0xCBF43926U);
}

TEST(LinkFrame, CobsMatchesThePublishedExamples) {
  // Cheshire & Baker's scheme; the examples are those usually quoted for it (without the
  // trailing delimiter, which encodeFrame adds).
  EXPECT_EQ(encode({0x00}), (Bytes{0x01, 0x01}));
  EXPECT_EQ(encode({0x00, 0x00}), (Bytes{0x01, 0x01, 0x01}));
  EXPECT_EQ(encode({0x00, 0x11, 0x00}), (Bytes{0x01, 0x02, 0x11, 0x01}));
  EXPECT_EQ(encode({0x11, 0x22, 0x00, 0x33}), (Bytes{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(encode({0x11, 0x22, 0x33, 0x44}), (Bytes{0x05, 0x11, 0x22, 0x33, 0x44}));
  EXPECT_EQ(encode({0x11, 0x00, 0x00, 0x00}), (Bytes{0x02, 0x11, 0x01, 0x01, 0x01}));
  Bytes full = {0xFF};  // 01..FE: one full block, no further code byte
  const Bytes data = range(0x01, 254);
  full.insert(full.end(), data.begin(), data.end());
  EXPECT_EQ(encode(data), full);
  Bytes after_zero = {0x01, 0xFF};  // 00 01..FE
  after_zero.insert(after_zero.end(), data.begin(), data.end());
  Bytes with_zero = {0x00};
  with_zero.insert(with_zero.end(), data.begin(), data.end());
  EXPECT_EQ(encode(with_zero), after_zero);
  Bytes longer = range(0x01, 255);  // 01..FF: a full block and one byte more
  Bytes longer_encoded = {0xFF};
  longer_encoded.insert(longer_encoded.end(), longer.begin(), longer.begin() + 254);
  longer_encoded.insert(longer_encoded.end(), {0x02, 0xFF});
  EXPECT_EQ(encode(longer), longer_encoded);
  for (const Bytes& example : {Bytes{0x00}, Bytes{0x11, 0x22, 0x00, 0x33}, data, with_zero, longer}) {
    EXPECT_EQ(decode(encode(example)), example);
  }
}

TEST(LinkFrame, CobsRoundTripsRandomDataAndRejectsBadBlocks) {
  std::mt19937 random(5);
  std::uniform_int_distribution<int> byte(0, 255), length(1, 1200), sparse(0, 3);
  for (int trial = 0; trial < 500; ++trial) {
    Bytes in(static_cast<std::size_t>(length(random)));
    const bool many_zeros = trial % 2 == 0;
    for (auto& b : in) b = static_cast<std::uint8_t>(many_zeros && sparse(random) == 0 ? 0 : byte(random));
    const Bytes encoded = encode(in);
    ASSERT_FALSE(encoded.empty());
    ASSERT_LE(encoded.size(), doggy::fw::cobsMaxEncodedSize(in.size()));
    for (const std::uint8_t b : encoded) ASSERT_NE(b, 0x00);
    ASSERT_EQ(decode(encoded), in) << "trial " << trial;
  }
  EXPECT_TRUE(decode({0x03, 0x11}).empty());        // a code running past the end
  EXPECT_TRUE(decode({0x03, 0x00, 0x11}).empty());  // a zero inside
  EXPECT_TRUE(decode({0x05, 0x11, 0x22, 0x33, 0x44}, 3).empty());  // capacity too small
  Bytes small(2);
  EXPECT_EQ(doggy::fw::cobsEncode(range(1, 5).data(), 5, small.data(), small.size()), 0u);
}

TEST(LinkFrame, CobsEncodesIntoExactlyTheRoomItNeeds) {
  // With zeros in the data the encoding is shorter than cobsMaxEncodedSize; a buffer of exactly
  // its size (the capacity-checked encoder) gives the same bytes, one byte less gives 0.
  std::mt19937 random(17);
  std::uniform_int_distribution<int> byte(0, 255), length(254, 1500);
  for (int trial = 0; trial < 200; ++trial) {
    Bytes in(static_cast<std::size_t>(length(random)));
    for (std::size_t i = 0; i < in.size(); ++i) {  // a zero at least every 200 bytes: no full block
      in[i] = static_cast<std::uint8_t>(i % 200 == 199 || byte(random) % 64 == 0 ? 0 : byte(random));
    }
    const Bytes roomy = encode(in);
    ASSERT_LT(roomy.size(), doggy::fw::cobsMaxEncodedSize(in.size())) << "trial " << trial;
    Bytes exact(roomy.size());
    ASSERT_EQ(doggy::fw::cobsEncode(in.data(), in.size(), exact.data(), exact.size()), roomy.size());
    EXPECT_EQ(exact, roomy) << "trial " << trial;
    EXPECT_EQ(doggy::fw::cobsEncode(in.data(), in.size(), exact.data(), exact.size() - 1), 0u);
  }
}

Bytes frame(MessageType type, std::uint16_t sequence, const Bytes& payload) {
  Bytes out(doggy::fw::maxEncodedFrameSize(kPayload));
  const FrameHeader header{type, sequence, 0xB007'1D00U};
  const std::size_t n = doggy::fw::encodeFrame<kPayload>(header, payload.data(), payload.size(), out.data(), out.size());
  out.resize(n);
  return out;
}

std::vector<Bytes> feed(Decoder& decoder, const Bytes& stream, std::vector<FrameError>* errors = nullptr) {
  std::vector<Bytes> frames;
  for (const std::uint8_t b : stream) {
    const auto result = decoder.push(b);
    if (result == Decoder::Result::kFrame) {
      frames.emplace_back(decoder.payload(), decoder.payload() + decoder.payloadSize());
    } else if (result == Decoder::Result::kRejected && errors != nullptr) {
      errors->push_back(decoder.lastError());
    }
  }
  return frames;
}

TEST(LinkFrame, FramesRoundTripWithTheirHeader) {
  Decoder decoder;
  const Bytes payload = range(0x00, 300);  // zeros and every other value
  const Bytes wire = frame(MessageType::kGains, 65535, payload);
  EXPECT_EQ(wire.back(), 0x00);
  for (std::size_t i = 0; i + 1 < wire.size(); ++i) ASSERT_NE(wire[i], 0x00);
  const std::vector<Bytes> frames = feed(decoder, wire);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0], payload);
  EXPECT_EQ(decoder.header().type, MessageType::kGains);
  EXPECT_EQ(decoder.header().sequence, 65535);
  EXPECT_EQ(decoder.header().boot_id, 0xB007'1D00U);
  // An empty payload is a valid frame (a heartbeat).
  EXPECT_EQ(feed(decoder, frame(MessageType::kHeartbeat, 1, {})).size(), 1u);
  EXPECT_EQ(decoder.payloadSize(), 0u);
  EXPECT_EQ(decoder.framesAccepted(), 2u);
  // Too large a payload or too small a buffer is refused, not truncated.
  Bytes big(kPayload + 1, 0x55), out(doggy::fw::maxEncodedFrameSize(kPayload + 1));
  EXPECT_EQ(doggy::fw::encodeFrame<kPayload>({}, big.data(), big.size(), out.data(), out.size()), 0u);
  EXPECT_EQ(doggy::fw::encodeFrame<kPayload>({}, payload.data(), payload.size(), out.data(), 10), 0u);
}

TEST(LinkFrame, TheDecoderResynchronisesAfterLostAndFlippedBytes) {
  const Bytes a = range(0x10, 40), b = range(0x00, 40), c = range(0x80, 40);
  const Bytes fa = frame(MessageType::kState, 1, a), fb = frame(MessageType::kState, 2, b),
              fc = frame(MessageType::kState, 3, c);
  std::mt19937 random(11);
  for (int trial = 0; trial < 200; ++trial) {
    Bytes damaged = fb;
    std::uniform_int_distribution<std::size_t> at(0, damaged.size() - 2);  // never the delimiter
    const std::size_t index = at(random);
    if (trial % 2 == 0) {
      damaged.erase(damaged.begin() + static_cast<std::ptrdiff_t>(index));  // a lost byte
    } else {
      std::uniform_int_distribution<int> bit(0, 7);
      damaged[index] = static_cast<std::uint8_t>(damaged[index] ^ (1U << bit(random)));  // a flipped bit
    }
    Bytes stream = fa;
    stream.insert(stream.end(), damaged.begin(), damaged.end());
    stream.insert(stream.end(), fc.begin(), fc.end());
    Decoder decoder;
    std::vector<FrameError> errors;
    const std::vector<Bytes> frames = feed(decoder, stream, &errors);
    // The damaged frame never comes through; the ones around it always do. (A flip that makes
    // a zero splits the frame in two, so two rejections are possible.)
    ASSERT_GE(frames.size(), 2u) << "trial " << trial;
    EXPECT_EQ(frames.front(), a);
    EXPECT_EQ(frames.back(), c);
    ASSERT_EQ(frames.size(), 2u) << "trial " << trial << ": a damaged frame was accepted";
    EXPECT_GE(errors.size(), 1u);
  }
}

TEST(LinkFrame, OverlongInputIsDroppedWithoutOverflowAndCounted) {
  Decoder decoder;
  Bytes noise(Decoder::kMaxEncoded + 100, 0x5A);
  noise.push_back(0x00);
  std::vector<FrameError> errors;
  EXPECT_TRUE(feed(decoder, noise, &errors).empty());
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_EQ(errors[0], FrameError::kTooLong);
  EXPECT_EQ(decoder.framesRejected(FrameError::kTooLong), 1u);
  // Noise of delimiters alone is ignored; a short block, a bad version and an unknown type are
  // counted by reason; then a good frame still arrives.
  feed(decoder, {0x00, 0x00, 0x00});
  feed(decoder, {0x03, 0x11, 0x22, 0x00});
  EXPECT_EQ(decoder.framesRejected(FrameError::kTooShort), 1u);
  Bytes body = {2, 1, 0, 0, 0, 0, 0, 0};  // version 2
  std::uint8_t crc[4];
  doggy::fw::detail::writeLe32(crc, doggy::fw::crc32(body.data(), body.size()));
  body.insert(body.end(), crc, crc + 4);
  Bytes wire = encode(body);
  wire.push_back(0x00);
  feed(decoder, wire);
  EXPECT_EQ(decoder.framesRejected(FrameError::kVersion), 1u);
  body = {1, 99, 0, 0, 0, 0, 0, 0};  // type 99
  doggy::fw::detail::writeLe32(crc, doggy::fw::crc32(body.data(), body.size()));
  body.insert(body.end(), crc, crc + 4);
  wire = encode(body);
  wire.push_back(0x00);
  feed(decoder, wire);
  EXPECT_EQ(decoder.framesRejected(FrameError::kType), 1u);
  EXPECT_EQ(feed(decoder, frame(MessageType::kMode, 7, {1})).size(), 1u);
  EXPECT_EQ(decoder.framesRejected(FrameError::kNone), 0u);
}

// The decoder un-stuffs and checks incrementally; the reference below is the buffered algorithm
// (collect up to the delimiter, cobsDecode, crc32 over the body). Over random streams of good,
// damaged and overlong frames and noise, both decoders — fed byte by byte and in random chunks —
// accept exactly the frames the reference accepts, with the same header and payload, and reject
// the others for the same reason (a frame that is both invalid and overlong may be reported as
// either kCobs or kTooLong).
struct Event {
  bool accepted;
  FrameError error;
  FrameHeader header;
  Bytes payload;
};

std::vector<Event> referenceDecode(const Bytes& stream) {
  std::vector<Event> events;
  Bytes block, frame(Decoder::kMaxFrame);
  for (const std::uint8_t b : stream) {
    if (b != 0x00) {
      block.push_back(b);
      continue;
    }
    if (block.empty()) continue;
    const std::size_t n = doggy::fw::cobsDecode(block.data(), block.size(), frame.data(), frame.size());
    Event e{false, FrameError::kNone, {}, {}};
    if (n == 0) {
      Bytes unlimited(block.size());
      const std::size_t full = doggy::fw::cobsDecode(block.data(), block.size(), unlimited.data(), unlimited.size());
      e.error = full > Decoder::kMaxFrame ? FrameError::kTooLong : FrameError::kCobs;
    } else if (n < 12) {
      e.error = FrameError::kTooShort;
    } else if (doggy::fw::crc32(frame.data(), n - 4) != doggy::fw::detail::readLe32(frame.data() + n - 4)) {
      e.error = FrameError::kCrc;
    } else if (frame[0] != 1) {
      e.error = FrameError::kVersion;
    } else if (!doggy::fw::isMessageType(frame[1])) {
      e.error = FrameError::kType;
    } else {
      e.accepted = true;
      e.header = {static_cast<MessageType>(frame[1]), doggy::fw::detail::readLe16(frame.data() + 2),
                  doggy::fw::detail::readLe32(frame.data() + 4)};
      e.payload.assign(frame.begin() + 8, frame.begin() + static_cast<std::ptrdiff_t>(n - 4));
    }
    events.push_back(e);
    block.clear();
  }
  return events;
}

Event eventOf(const Decoder& decoder, Decoder::Result result) {
  if (result == Decoder::Result::kFrame) {
    return {true, FrameError::kNone, decoder.header(),
            Bytes(decoder.payload(), decoder.payload() + decoder.payloadSize())};
  }
  return {false, decoder.lastError(), {}, {}};
}

TEST(LinkFrame, TheIncrementalDecoderAgreesWithTheBufferedReference) {
  std::mt19937 random(2024);
  std::uniform_int_distribution<int> byte(0, 255), percent(0, 99), length(0, static_cast<int>(kPayload) + 40);
  for (int trial = 0; trial < 300; ++trial) {
    Bytes stream;
    for (int unit = 0; unit < 20; ++unit) {
      const int kind = percent(random);
      if (kind < 10) {  // noise, sometimes long enough to overflow
        const std::size_t n = static_cast<std::size_t>(percent(random) < 20 ? 700 + percent(random) * 10 : percent(random));
        for (std::size_t i = 0; i < n; ++i) stream.push_back(static_cast<std::uint8_t>(byte(random)));
        continue;
      }
      Bytes payload(static_cast<std::size_t>(length(random)) % (kPayload + 1));
      const int style = percent(random);
      if (style < 35) {  // sparse bytes: a zero in three
        for (auto& b : payload) b = static_cast<std::uint8_t>(percent(random) < 30 ? 0 : byte(random));
      } else if (style < 70) {  // whole zero and nonzero words, as gains with many zero floats
        for (std::size_t w = 0; w < payload.size(); w += 4) {
          const bool zero_word = percent(random) < 65;
          for (std::size_t i = w; i < std::min(w + 4, payload.size()); ++i) {
            payload[i] = static_cast<std::uint8_t>(zero_word ? 0 : 1 + byte(random) % 255);
          }
        }
      } else {
        for (auto& b : payload) b = static_cast<std::uint8_t>(byte(random));
      }
      Bytes wire = frame(static_cast<MessageType>(1 + percent(random) % 7), static_cast<std::uint16_t>(byte(random)), payload);
      if (kind < 50) {  // damaged: a flip, a drop or an insert anywhere (the delimiter too)
        std::uniform_int_distribution<std::size_t> at(0, wire.size() - 1);
        const std::size_t i = at(random);
        if (kind < 25) {
          wire[i] = static_cast<std::uint8_t>(wire[i] ^ (1U << (percent(random) % 8)));
        } else if (kind < 40) {
          wire.erase(wire.begin() + static_cast<std::ptrdiff_t>(i));
        } else {
          wire.insert(wire.begin() + static_cast<std::ptrdiff_t>(i), static_cast<std::uint8_t>(byte(random)));
        }
      }
      stream.insert(stream.end(), wire.begin(), wire.end());
    }
    stream.push_back(0x00);

    const std::vector<Event> expected = referenceDecode(stream);
    Decoder bytewise, chunked;
    std::vector<Event> got_bytewise, got_chunked;
    for (const std::uint8_t b : stream) {
      const auto result = bytewise.push(b);
      if (result != Decoder::Result::kNeedMore) got_bytewise.push_back(eventOf(bytewise, result));
    }
    std::size_t at = 0;
    while (at < stream.size()) {
      std::size_t chunk = std::min<std::size_t>(1 + static_cast<std::size_t>(byte(random)) * 8, stream.size() - at);
      while (chunk > 0) {
        Decoder::Result result;
        const std::size_t n = chunked.push(stream.data() + at, chunk, result);
        ASSERT_GE(n, 1u);
        ASSERT_LE(n, chunk);
        at += n;
        chunk -= n;
        if (result != Decoder::Result::kNeedMore) got_chunked.push_back(eventOf(chunked, result));
      }
    }
    ASSERT_EQ(got_bytewise.size(), expected.size()) << "trial " << trial;
    ASSERT_EQ(got_chunked.size(), expected.size()) << "trial " << trial;
    for (std::size_t i = 0; i < expected.size(); ++i) {
      const Event& e = expected[i];
      for (const Event* g : {&got_bytewise[i], &got_chunked[i]}) {
        ASSERT_EQ(g->accepted, e.accepted) << "trial " << trial << " frame " << i;
        if (e.accepted) {
          EXPECT_EQ(g->header.type, e.header.type);
          EXPECT_EQ(g->header.sequence, e.header.sequence);
          EXPECT_EQ(g->header.boot_id, e.header.boot_id);
          EXPECT_EQ(g->payload, e.payload);
        } else if (e.error == FrameError::kCobs || e.error == FrameError::kTooLong) {
          EXPECT_TRUE(g->error == FrameError::kCobs || g->error == FrameError::kTooLong) << "trial " << trial;
        } else {
          EXPECT_EQ(g->error, e.error) << "trial " << trial << " frame " << i;
        }
      }
      EXPECT_EQ(got_bytewise[i].error, got_chunked[i].error);  // the two feeding styles agree exactly
    }
    EXPECT_EQ(bytewise.framesAccepted(), chunked.framesAccepted());
    for (std::size_t e = 0; e < doggy::fw::kFrameErrorCount; ++e) {
      EXPECT_EQ(bytewise.framesRejected(static_cast<FrameError>(e)), chunked.framesRejected(static_cast<FrameError>(e)));
    }
  }
}

TEST(LinkFrame, EncodingNeedsRoomForTheLargestEncodingAndNoOtherBuffer) {
  // encodeFrame assembles the frame at the end of `out` and encodes it in place: the result is
  // the same as encoding a separate copy, and one byte less room than maxEncodedFrameSize is
  // refused rather than overrun.
  std::mt19937 random(8);
  std::uniform_int_distribution<int> byte(0, 255);
  for (const std::size_t size : {std::size_t{0}, std::size_t{1}, std::size_t{241}, std::size_t{242}, std::size_t{496},
                                 std::size_t{kPayload}}) {
    for (const bool zeros : {false, true}) {
      Bytes payload(size);
      for (auto& b : payload) b = static_cast<std::uint8_t>(zeros ? byte(random) % 3 : 1 + byte(random) % 255);
      const FrameHeader header{MessageType::kGains, 0x0101, 0x01010101U};
      Bytes plain(8 + size + 4, 0x01);  // version 1, GAINS, sequence and boot id 0x01…
      plain[1] = 2;
      for (std::size_t i = 0; i < size; ++i) plain[8 + i] = payload[i];
      doggy::fw::detail::writeLe32(plain.data() + 8 + size, doggy::fw::crc32(plain.data(), 8 + size));
      Bytes expected = encode(plain);
      expected.push_back(0x00);
      const std::size_t room = doggy::fw::maxEncodedFrameSize(size);
      Bytes out(room + 8, 0xEE);
      EXPECT_EQ(doggy::fw::encodeFrame<kPayload>(header, payload.data(), size, out.data(), room), expected.size());
      EXPECT_EQ(Bytes(out.begin(), out.begin() + static_cast<std::ptrdiff_t>(expected.size())), expected);
      for (std::size_t i = room; i < out.size(); ++i) EXPECT_EQ(out[i], 0xEE) << "wrote past the room";
      EXPECT_EQ(doggy::fw::encodeFrame<kPayload>(header, payload.data(), size, out.data(), room - 1), 0u);
    }
  }
}

}  // namespace
