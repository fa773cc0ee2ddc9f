#include "doggy/sound/room.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace doggy::sound {
namespace {

// Sabine's constant 24 ln(10) / c at c ≈ 343 m/s, in s/m: the customary 0.161.
constexpr double kSabineConstant_s_per_m = 0.161;

double volume_m3(const ShoeboxRoom& room) { return room.size_m.prod(); }

double surface_m2(const ShoeboxRoom& room) {
  const Eigen::Vector3d& size = room.size_m;
  return 2.0 * (size.x() * size.y() + size.x() * size.z() + size.y() * size.z());
}

void checkRoom(const ShoeboxRoom& room) {
  if (!(room.size_m.minCoeff() > 0.0) || !room.size_m.allFinite() || !(room.rt60_s > 0.0)) {
    throw std::invalid_argument("room: size and RT60 must be positive");
  }
}

double sabineRatio(const ShoeboxRoom& room) {
  checkRoom(room);
  return kSabineConstant_s_per_m * volume_m3(room) / (surface_m2(room) * room.rt60_s);
}

bool inside(const ShoeboxRoom& room, const Eigen::Vector3d& point_m) {
  return (point_m.array() > 0.0).all() && (point_m.array() < room.size_m.array()).all();
}

/// The image's coordinate along one axis and its wall hits: Allen & Berkley's x = (1 − 2q) x_s
/// + 2 n L hits the walls |n − q| + |n| times.
struct AxisImage {
  double coordinate_m;
  int reflections;
};

AxisImage axisImage(double source_m, double length_m, int cell, int mirrored) {
  return {(1 - 2 * mirrored) * source_m + 2.0 * cell * length_m, std::abs(cell - mirrored) + std::abs(cell)};
}

/// Schroeder's integral of the direction-averaged energy for a = 1, at path length r:
/// Σ_j w_j e^{−2 r g_j} / (2 g_j), g_j = Σ_i |u_i| / L_i over an octant's grid of directions.
struct DirectionAverage {
  std::vector<double> weight;
  std::vector<double> hits_per_m;
  double schroeder(double path_m) const {
    double sum = 0.0;
    for (std::size_t j = 0; j < weight.size(); ++j) {
      sum += weight[j] * std::exp(-2.0 * path_m * hits_per_m[j]) / (2.0 * hits_per_m[j]);
    }
    return sum;
  }
  /// The path length where the integral has fallen to `level_dB` (bisection: it falls monotonically).
  double pathAt(double level_dB) const {
    const double target = schroeder(0.0) * std::pow(10.0, level_dB / 10.0);
    double low = 0.0, high = 1.0;
    while (schroeder(high) > target) high *= 2.0;
    for (int iteration = 0; iteration < 100; ++iteration) {
      const double middle = 0.5 * (low + high);
      (schroeder(middle) > target ? low : high) = middle;
    }
    return 0.5 * (low + high);
  }
};

DirectionAverage directionAverage(const ShoeboxRoom& room) {
  constexpr int kSteps = 96;  // per angle over the octant: the decay converges to 1e-4 well before
  DirectionAverage average;
  const double step_rad = 0.5 * std::numbers::pi / kSteps;
  for (int polar = 0; polar < kSteps; ++polar) {
    const double theta = (polar + 0.5) * step_rad;
    for (int azimuth = 0; azimuth < kSteps; ++azimuth) {
      const double phi = (azimuth + 0.5) * step_rad;
      const Eigen::Vector3d direction(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      average.weight.push_back(std::sin(theta));
      average.hits_per_m.push_back((direction.array() / room.size_m.array()).sum());
    }
  }
  return average;
}

/// The second-order Butterworth high-pass by the bilinear transform, run forward over `signal`.
void highPass(std::vector<double>& signal, double cutoff_Hz, double sample_rate_Hz) {
  const double k = std::tan(std::numbers::pi * cutoff_Hz / sample_rate_Hz);
  const double norm = 1.0 / (1.0 + std::numbers::sqrt2 * k + k * k);
  const double b0 = norm, b1 = -2.0 * norm, b2 = norm;
  const double a1 = 2.0 * (k * k - 1.0) * norm, a2 = (1.0 - std::numbers::sqrt2 * k + k * k) * norm;
  double x1 = 0.0, x2 = 0.0, y1 = 0.0, y2 = 0.0;
  for (double& value : signal) {
    const double y = b0 * value + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
    x2 = x1;
    x1 = value;
    y2 = y1;
    y1 = y;
    value = y;
  }
}

}  // namespace

double imageSourceReflectionCoefficient(const ShoeboxRoom& room, double speed_of_sound_mps) {
  checkRoom(room);
  const DirectionAverage average = directionAverage(room);
  // The least-squares line through the level between −5 and −25 dB, as the measurement does.
  const double start_m = average.pathAt(-5.0), end_m = average.pathAt(-25.0);
  const double initial = average.schroeder(0.0);
  constexpr int kPoints = 200;
  double sum_r = 0.0, sum_level = 0.0, sum_rr = 0.0, sum_rl = 0.0;
  for (int point = 0; point < kPoints; ++point) {
    const double path_m = start_m + (end_m - start_m) * point / (kPoints - 1.0);
    const double level_dB = 10.0 * std::log10(average.schroeder(path_m) / initial);
    sum_r += path_m;
    sum_level += level_dB;
    sum_rr += path_m * path_m;
    sum_rl += path_m * level_dB;
  }
  const double slope_dB_per_m = (kPoints * sum_rl - sum_r * sum_level) / (kPoints * sum_rr - sum_r * sum_r);
  const double decay_path_for_unit_attenuation_m = -60.0 / slope_dB_per_m;
  return std::exp(-decay_path_for_unit_attenuation_m / (speed_of_sound_mps * room.rt60_s));
}

double sabineAbsorption(const ShoeboxRoom& room) {
  const double absorption = sabineRatio(room);
  if (absorption > 1.0) {
    throw std::invalid_argument(fmt::format("room: RT60 {} s is shorter than Sabine allows (absorption {} > 1)",
                                            room.rt60_s, absorption));
  }
  return absorption;
}

double eyringAbsorption(const ShoeboxRoom& room) { return 1.0 - std::exp(-sabineRatio(room)); }

double reflectionCoefficient(double absorption) { return std::sqrt(1.0 - std::clamp(absorption, 0.0, 1.0)); }

void addFractionalImpulse(std::vector<double>& signal, double delay_samples, double gain, int half_width) {
  const auto centre = static_cast<long>(std::floor(delay_samples));
  const long size = static_cast<long>(signal.size());
  for (long tap = centre - half_width + 1; tap <= centre + half_width; ++tap) {
    if (tap < 0 || tap >= size) continue;
    const double offset = static_cast<double>(tap) - delay_samples;
    const double sinc = std::abs(offset) < 1e-12 ? 1.0 : std::sin(std::numbers::pi * offset) / (std::numbers::pi * offset);
    // The Hann window centred on the delay itself, zero at ±half_width: symmetric about it.
    const double window = 0.5 + 0.5 * std::cos(std::numbers::pi * offset / static_cast<double>(half_width));
    signal[static_cast<std::size_t>(tap)] += gain * sinc * window;
  }
}

std::vector<double> roomImpulseResponse(const ShoeboxRoom& room, const Eigen::Vector3d& source_m,
                                        const Eigen::Vector3d& receiver_m, const ImageSourceSettings& settings) {
  checkRoom(room);
  if (!inside(room, source_m) || !inside(room, receiver_m)) {
    throw std::invalid_argument("room: source and receiver must be inside the room");
  }
  const double length_s = settings.length_s > 0.0 ? settings.length_s : room.rt60_s;
  const double max_path_m = length_s * settings.speed_of_sound_mps;
  const double beta = settings.absorption == AbsorptionRule::kImageSourceDecay
                          ? imageSourceReflectionCoefficient(room, settings.speed_of_sound_mps)
                          : reflectionCoefficient(settings.absorption == AbsorptionRule::kEyring ? eyringAbsorption(room)
                                                                                               : sabineAbsorption(room));
  std::vector<double> response(static_cast<std::size_t>(std::ceil(length_s * settings.sample_rate_Hz)) +
                               static_cast<std::size_t>(settings.kernel_half_width));
  Eigen::Vector3i cells;
  for (int axis = 0; axis < 3; ++axis) cells[axis] = static_cast<int>(std::ceil(max_path_m / (2.0 * room.size_m[axis]))) + 1;
  for (int nx = -cells.x(); nx <= cells.x(); ++nx) {
    for (int ny = -cells.y(); ny <= cells.y(); ++ny) {
      for (int nz = -cells.z(); nz <= cells.z(); ++nz) {
        for (int mirror = 0; mirror < 8; ++mirror) {
          const AxisImage x = axisImage(source_m.x(), room.size_m.x(), nx, mirror & 1);
          const AxisImage y = axisImage(source_m.y(), room.size_m.y(), ny, (mirror >> 1) & 1);
          const AxisImage z = axisImage(source_m.z(), room.size_m.z(), nz, (mirror >> 2) & 1);
          const int order = x.reflections + y.reflections + z.reflections;
          if (settings.max_order >= 0 && order > settings.max_order) continue;
          const double path_m = (Eigen::Vector3d(x.coordinate_m, y.coordinate_m, z.coordinate_m) - receiver_m).norm();
          if (path_m > max_path_m) continue;
          const double gain = std::pow(beta, order) / (4.0 * std::numbers::pi * path_m);
          addFractionalImpulse(response, path_m / settings.speed_of_sound_mps * settings.sample_rate_Hz, gain,
                               settings.kernel_half_width);
        }
      }
    }
  }
  if (settings.high_pass_Hz > 0.0) highPass(response, settings.high_pass_Hz, settings.sample_rate_Hz);
  return response;
}

double schroederReverberationTime_s(std::span<const double> impulse_response, double sample_rate_Hz,
                                    std::size_t start_sample, double fit_range_dB) {
  if (start_sample >= impulse_response.size()) throw std::invalid_argument("Schroeder: start after the response");
  const std::size_t count = impulse_response.size() - start_sample;
  std::vector<double> backward(count);
  double energy = 0.0;
  for (std::size_t index = count; index-- > 0;) {
    const double value = impulse_response[start_sample + index];
    energy += value * value;
    backward[index] = energy;
  }
  if (!(energy > 0.0)) throw std::invalid_argument("Schroeder: a silent response has no decay");
  // The least-squares line level(t) = a + b t through the samples between −5 and −5 − range dB.
  double sum_t = 0.0, sum_level = 0.0, sum_tt = 0.0, sum_tl = 0.0;
  std::size_t points = 0;
  for (std::size_t index = 0; index < count; ++index) {
    const double level_dB = 10.0 * std::log10(backward[index] / energy);
    if (level_dB > -5.0) continue;
    if (level_dB < -5.0 - fit_range_dB) break;
    const double time_s = static_cast<double>(index) / sample_rate_Hz;
    sum_t += time_s;
    sum_level += level_dB;
    sum_tt += time_s * time_s;
    sum_tl += time_s * level_dB;
    ++points;
  }
  if (points < 2) throw std::invalid_argument("Schroeder: the response is too short for the fit range");
  const double n = static_cast<double>(points);
  const double slope_dB_per_s = (n * sum_tl - sum_t * sum_level) / (n * sum_tt - sum_t * sum_t);
  return -60.0 / slope_dB_per_s;
}

}  // namespace doggy::sound
