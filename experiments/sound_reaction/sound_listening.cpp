#include "sound_listening.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <numbers>
#include <span>
#include <stdexcept>
#include <unistd.h>

#include <fmt/format.h>

#include "doggy/sound/random_stream.hpp"
#include "doggy/sound/wav_file.hpp"
#include "json_summary.hpp"

namespace doggy::experiments {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kOutlier_rad = 10.0 * kPi / 180.0;
// The scene lasts until the sound's reverberation has died away.
constexpr double kAfterSound_s = 0.4;
constexpr double kHandHeightMin_m = 1.0, kHandHeightMax_m = 1.7;

double secondsSince(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

std::vector<double> espeakSpeech(double sample_rate_Hz) {
  const std::filesystem::path file =
      std::filesystem::temp_directory_path() / fmt::format("doggy-listen-speech-{}.wav", ::getpid());
  const std::string command =
      fmt::format("espeak-ng --stdout 'Doggy, turn around and look at me!' > '{}' 2>/dev/null", file.string());
  if (std::system(command.c_str()) != 0) {
    std::filesystem::remove(file);
    throw std::runtime_error("--sound speech: espeak-ng is not installed or failed (Debian package espeak-ng)");
  }
  std::vector<double> speech = sound::readMonoWav(file, sample_rate_Hz);
  std::filesystem::remove(file);
  return speech;
}

}  // namespace

std::size_t audioBlockSamples(const sound::LocaliserSettings& settings) { return settings.filter.frame_samples / 2; }

std::vector<HeardSound> listenInBlocks(const sound::StereoSignal& signal, const sound::MicrophonePair& pair,
                                       const sound::LocaliserSettings& settings) {
  sound::Localiser localiser(pair, settings);
  const std::size_t block = audioBlockSamples(settings);
  std::vector<HeardSound> heard;
  const std::span<const double> left(signal.left), right(signal.right);
  for (std::size_t start = 0; start < left.size(); start += block) {
    const std::size_t count = std::min(block, left.size() - start);
    const double available_s = static_cast<double>(start + count) / signal.sample_rate_Hz;
    for (const sound::DirectionEstimate& estimate : localiser.push(left.subspan(start, count), right.subspan(start, count))) {
      heard.push_back({estimate, available_s});
    }
  }
  for (const sound::DirectionEstimate& estimate : localiser.finish()) heard.push_back({estimate, signal.duration_s()});
  return heard;
}

const std::vector<std::string>& sceneSoundNames() {
  static const std::vector<std::string> names = {"clap", "snap", "whistle", "speech"};
  return names;
}

SceneSound sceneSound(const std::string& name, double sample_rate_Hz) {
  if (name == "clap") return {sound::SoundKind::kClap, std::nullopt, name};
  if (name == "snap") return {sound::SoundKind::kSnap, std::nullopt, name};
  if (name == "whistle") return {sound::SoundKind::kWhistle, std::nullopt, name};
  if (name == "speech") return {sound::SoundKind::kClap, espeakSpeech(sample_rate_Hz), name};
  throw std::invalid_argument("--sound: must be clap, snap, whistle or speech, got '" + name + "'");
}

namespace {

sound::SceneSettings sceneSettings(const SceneTrialSettings& settings, double yaw_rad) {
  sound::SceneSettings scene;
  scene.room = {settings.room_size_m, settings.rt60_s};
  scene.robot_base_m = Eigen::Vector3d(0.5 * settings.room_size_m.x(), 0.5 * settings.room_size_m.y(), 0.0);
  scene.base_to_yaw_m = settings.base_to_yaw_m;
  scene.snr_dB = settings.snr_dB;
  scene.yaw_rad = yaw_rad;
  return scene;
}

}  // namespace

sound::StereoSignal renderSceneSound(const sound::MicrophonePair& pair, const SceneSound& sound,
                                     const SceneTrialSettings& settings, const Eigen::Vector3d& source_in_base_m,
                                     double yaw_rad, std::uint64_t seed) {
  sound::SceneSettings scene = sceneSettings(settings, yaw_rad);
  std::vector<double> signal = sound.recorded ? *sound.recorded : sound::synthesiseSound(sound.kind, pair.sample_rate_Hz, seed);
  scene.duration_s = kSceneSoundStart_s + static_cast<double>(signal.size()) / pair.sample_rate_Hz + kAfterSound_s;
  const sound::SceneSource sources[] = {{std::move(signal), sound::baseToRoom_m(source_in_base_m, scene), kSceneSoundStart_s}};
  return sound::renderScene(sources, pair, scene, seed ^ std::uint64_t{0x5eed});
}

double directArrival_s(const sound::MicrophonePair& pair, const SceneTrialSettings& settings,
                       const Eigen::Vector3d& source_in_base_m, double yaw_rad) {
  const auto distance_m = [&](const Eigen::Vector3d& microphone_m) {
    return (source_in_base_m - sound::yawBodyToBase_m(microphone_m, yaw_rad, settings.base_to_yaw_m)).norm();
  };
  return kSceneSoundStart_s + std::min(distance_m(pair.left_m), distance_m(pair.right_m)) / pair.speed_of_sound_mps;
}

SceneTrial runSceneTrial(const sound::MicrophonePair& pair, const SceneSound& sound, const SceneTrialSettings& settings,
                         std::uint64_t seed, int index) {
  const auto trial_seed = seed * std::uint64_t{1000003} + static_cast<std::uint64_t>(index);
  sound::RandomStream random(trial_seed);
  SceneTrial trial;
  trial.index = index;
  trial.yaw_rad = random.uniform(-kPi, kPi);
  const double bearing_in_base_rad = random.uniform(-kPi, kPi);  // all round the robot
  trial.range_m = random.uniform(settings.min_range_m, settings.max_range_m);
  const Eigen::Vector3d source_in_base_m(trial.range_m * std::cos(bearing_in_base_rad),
                                         trial.range_m * std::sin(bearing_in_base_rad),
                                         random.uniform(kHandHeightMin_m, kHandHeightMax_m));
  const sound::StereoSignal heard = renderSceneSound(pair, sound, settings, source_in_base_m, trial.yaw_rad, trial_seed);
  // The truth from the pair's centre in the yaw body frame, and eq. (6.1)'s angle of it.
  const Eigen::Vector3d centre_m =
      sound::yawBodyToBase_m(0.5 * (pair.left_m + pair.right_m), trial.yaw_rad, settings.base_to_yaw_m);
  trial.truth_bearing_rad = sound::wrapAngle_rad(sound::bearingInBase_rad(source_in_base_m - centre_m) - trial.yaw_rad);
  const double from_broadside_rad = sound::wrapAngle_rad(trial.truth_bearing_rad - pair.broadsideBearing_rad());
  trial.behind = std::abs(from_broadside_rad) > kPi / 2.0;
  trial.truth_angle_rad = std::asin(std::sin(from_broadside_rad));
  trial.audio_s = heard.duration_s();
  const auto started = std::chrono::steady_clock::now();
  const std::vector<HeardSound> estimates = listenInBlocks(heard, pair);
  trial.processing_s = secondsSince(started);
  trial.onsets = static_cast<int>(estimates.size());
  trial.detected = !estimates.empty();
  trial.error_rad = std::numeric_limits<double>::quiet_NaN();
  if (trial.detected) {
    trial.estimate = estimates.front().estimate;
    trial.error_rad = std::abs(trial.estimate.angle_rad - trial.truth_angle_rad);
  }
  return trial;
}

SceneStatistics sceneStatistics(const std::vector<SceneTrial>& trials) {
  SceneStatistics statistics;
  statistics.trials = static_cast<int>(trials.size());
  std::vector<double> errors_rad;
  double audio_s = 0.0, processing_s = 0.0;
  int outliers = 0;
  for (const SceneTrial& trial : trials) {
    audio_s += trial.audio_s;
    processing_s += trial.processing_s;
    if (!trial.detected) continue;
    errors_rad.push_back(trial.error_rad);
    outliers += trial.error_rad > kOutlier_rad ? 1 : 0;
  }
  statistics.detected = static_cast<int>(errors_rad.size());
  statistics.detected_rate = trials.empty() ? 0.0 : static_cast<double>(statistics.detected) / statistics.trials;
  statistics.outlier_rate_10deg = errors_rad.empty() ? 0.0 : static_cast<double>(outliers) / statistics.detected;
  statistics.median_angle_error_rad = lowerQuantile(errors_rad, 0.5);
  statistics.p90_angle_error_rad = lowerQuantile(errors_rad, 0.9);
  statistics.realtime_factor = processing_s > 0.0 ? audio_s / processing_s : 0.0;
  return statistics;
}

}  // namespace doggy::experiments
