// Writes the seed corpus of fuzz_link into the directory given as the only argument: for every
// message type a valid frame as it appears on the wire (the FrameDecoder path) and its bare
// payload (the decodePayload path), a stream of several frames, a frame with a damaged byte and
// a 10-step GAINS frame — so the fuzzer starts from inputs that reach every decoder's accepting
// path instead of having to find a CRC-32 by itself. Deterministic: the same files every run.
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "doggy/fw/link_frame.hpp"
#include "doggy/fw/link_messages.hpp"
#include "support/link_random.hpp"

namespace {

using namespace doggy::fw;
using Bytes = std::vector<std::uint8_t>;
constexpr std::size_t kCapacity = 2048;

bool write(const std::string& path, const Bytes& bytes) {
  std::FILE* file = std::fopen(path.c_str(), "wb");
  if (file == nullptr) return false;
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), file) == bytes.size();
  return std::fclose(file) == 0 && ok;
}

Bytes frameOf(MessageType type, std::uint16_t sequence, const Bytes& payload) {
  Bytes wire(maxEncodedFrameSize(payload.size()));
  wire.resize(encodeFrame<kCapacity>(FrameHeader{type, sequence, 0x5EED5EEDU}, payload.data(), payload.size(),
                                     wire.data(), wire.size()));
  return wire;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: %s DIRECTORY\n", argv[0]);
    return 2;
  }
  const std::string dir = argv[1];
  doggy::test::SplitMix64 random(0x5EED);
  static const char* const kNames[] = {"", "state", "gains", "mode", "heartbeat", "sensors", "actuation", "config"};
  Bytes stream;
  int files = 0;
  bool ok = true;
  for (std::uint8_t t = 1; t <= kMaxMessageType; ++t) {
    const auto type = static_cast<MessageType>(t);
    Bytes payload(kGainsMaxPayloadSize);
    payload.resize(doggy::test::randomPayload(random, type, payload.data(), payload.size()));
    const Bytes wire = frameOf(type, t, payload);
    ok = ok && write(dir + "/frame-" + kNames[t], wire) && write(dir + "/payload-" + kNames[t], payload);
    files += 2;
    stream.insert(stream.end(), wire.begin(), wire.end());
  }
  // Ten gain steps: the largest frame the firmware takes.
  Bytes gains(kGainsMaxPayloadSize);
  gains.resize(encodePayload(doggy::test::randomGains(random, kMaxGainStepsPerFrame), gains.data(), gains.size()));
  ok = ok && write(dir + "/frame-gains-10", frameOf(MessageType::kGains, 100, gains));
  // A stream with a repeated frame and a damaged one in it.
  Bytes damaged = stream;
  damaged[damaged.size() / 2] ^= 0x10;
  damaged.insert(damaged.end(), stream.begin(), stream.begin() + 40);
  ok = ok && write(dir + "/stream", stream) && write(dir + "/stream-damaged", damaged);
  files += 3;
  if (!ok) {
    std::fprintf(stderr, "could not write the seeds into %s\n", dir.c_str());
    return 1;
  }
  std::printf("%d seed files in %s\n", files, dir.c_str());
  return 0;
}
