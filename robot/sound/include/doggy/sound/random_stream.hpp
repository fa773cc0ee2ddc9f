#pragma once
// A random stream whose numbers do not depend on the standard library: std's distributions may
// differ between implementations, the mt19937_64 engine does not. So a seed names the same scene
// on every platform (the same construction as robot/perception's renderers).

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

namespace doggy::sound {

class RandomStream {
 public:
  explicit RandomStream(std::uint64_t seed) : engine_(seed) {}
  /// Uniform in [0, 1): the top 53 bits of the engine's output.
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double low, double high) { return low + (high - low) * uniform(); }
  /// Standard normal by Box–Muller (one of the pair; the other is dropped to keep the stream simple).
  double normal() {
    const double u = 1.0 - uniform();  // in (0, 1]: the logarithm stays finite
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * uniform());
  }

 private:
  std::mt19937_64 engine_;
};

}  // namespace doggy::sound
