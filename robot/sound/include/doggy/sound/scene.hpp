#pragma once
// Synthetic sound scenes for the tests and the commands: synthesised sources (clap, whistle,
// finger snap; speech comes from a WAV file, e.g. espeak-ng's), placed in a shoebox room
// (room.hpp) around the robot, heard at the microphones for a given yaw angle, with diffuse
// noise at a given SNR. Deterministic from a seed on every platform (random_stream.hpp).

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "doggy/sound/microphone_geometry.hpp"
#include "doggy/sound/room.hpp"

namespace doggy::sound {

/// Two channels at one sample rate.
struct StereoSignal {
  std::vector<double> left;
  std::vector<double> right;
  double sample_rate_Hz = 0.0;
  double duration_s() const { return static_cast<double>(left.size()) / sample_rate_Hz; }
};

enum class SoundKind { kClap, kWhistle, kSnap };

/// A synthesised sound, peak 1, varied by the seed:
/// clap — noise through a resonance near 1–2 kHz (the cupped hands), 0.5 ms rise, ~7 ms decay;
/// finger snap — a shorter, brighter burst (2.5–3.5 kHz, ~2.5 ms decay);
/// whistle — a 1.5–2.5 kHz tone with a 5 Hz vibrato of ±2 %, 0.4 s with soft ends.
std::vector<double> synthesiseSound(SoundKind kind, double sample_rate_Hz, std::uint64_t seed);

/// One source in the room: its signal, where (room coordinates) and when it starts.
struct SceneSource {
  std::vector<double> signal;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  double start_s = 0.0;
};

struct SceneSettings {
  ShoeboxRoom room;
  /// The foot of the yaw axis (the base frame W's origin) in room coordinates; W's x axis is the
  /// room's x axis.
  Eigen::Vector3d robot_base_m = Eigen::Vector3d(4.0, 3.0, 0.0);
  double yaw_rad = 0.0;          ///< q1: turns the microphones
  double base_to_yaw_m = 0.7798;  ///< the yaw body's height (geometry.base_to_yaw_m)
  double duration_s = 1.0;
  /// Signal-to-noise ratio: the sources' power at the left microphone over the samples where a
  /// source's direct sound is on (its arrival to arrival + its length) against the noise's power.
  /// Infinity: no noise.
  double snr_dB = std::numeric_limits<double>::infinity();
  ImageSourceSettings image_sources;  ///< speed of sound and sample rate are the pair's
};

/// The two microphones' signals. Throws std::invalid_argument for a source or microphone outside
/// the room.
StereoSignal renderScene(std::span<const SceneSource> sources, const MicrophonePair& pair, const SceneSettings& settings,
                         std::uint64_t seed);

/// A point given in the base frame W, in room coordinates.
Eigen::Vector3d baseToRoom_m(const Eigen::Vector3d& point_in_base_m, const SceneSettings& settings);

/// Diffuse (spherically isotropic) white noise at two points `distance_m` apart: per frequency
/// the channels' coherence is sin(kd)/(kd), k = 2πf/c (Habets & Gannot's construction: the right
/// channel mixes the left one's spectrum with an independent one). Unit variance per channel.
StereoSignal diffuseNoise(std::size_t samples, double distance_m, double speed_of_sound_mps, double sample_rate_Hz,
                          std::uint64_t seed);

/// Band-limited resampling (a Hann-windowed sinc of 32 taps each side at the lower of the two
/// Nyquist frequencies, × 0.95): any rate to any rate; both channels of a pair resampled alike
/// keep their delay.
std::vector<double> resample(std::span<const double> signal, double from_Hz, double to_Hz);

}  // namespace doggy::sound
