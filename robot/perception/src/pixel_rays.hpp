#pragma once
// Private to robot/perception: what the renderers share. The normalised coordinates of every
// pixel centre (the distortion inverted once per pixel by Newton's method), interpolated for
// samples within a pixel, and a random stream whose numbers do not depend on the standard
// library (std's distributions may differ between implementations, the engine does not).

#include <cmath>
#include <cstdint>
#include <numbers>
#include <random>

#include <opencv2/core.hpp>

#include "doggy/robot/parameters.hpp"

namespace doggy::perception::detail {

class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double uniform(double low, double high) { return low + (high - low) * uniform(); }
  double normal() {  // Box–Muller
    const double u = 1.0 - uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * uniform());
  }
  std::uint64_t next() { return engine_(); }

 private:
  std::mt19937_64 engine_;
};

/// Normalised coordinates of every pixel centre from (−1, −1) to (width, height), so that a
/// sample anywhere within a pixel can be interpolated. NaN where undistortion fails.
cv::Mat normalisedMap(const robot::CameraParameters& camera);

/// The normalised coordinates at pixel (x, y) ∈ [−0.5, size − 0.5], bilinear in the map.
cv::Vec2d interpolate(const cv::Mat& map, double x, double y);

}  // namespace doggy::perception::detail
