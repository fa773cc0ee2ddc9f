#pragma once
// Listening without moving (thesis §6.2): the localiser of robot/sound on a two-channel stream in
// audio blocks, as a sound card would deliver it, and the synthetic scenes of `doggy listen
// --scene`: one sound per trial from a random direction 3–6 m around the robot in a shoebox room,
// the robot's yaw random, each estimate against the truth. docs/sound.md.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "doggy/robot/parameters.hpp"
#include "doggy/sound/localiser.hpp"
#include "doggy/sound/scene.hpp"

namespace doggy::experiments {

/// The audio block a sound card hands over at a time: one hop of the onset detector's frames
/// (512 samples at 48 kHz, 10.7 ms), so an onset is seen as soon as its frame is complete.
std::size_t audioBlockSamples(const sound::LocaliserSettings& settings);

/// One localised sound of a stream and when the localiser gave it.
struct HeardSound {
  sound::DirectionEstimate estimate;
  /// The stream time at the end of the audio block whose push returned it, s: the earliest the
  /// robot can act on it.
  double available_s = 0.0;
};

/// The stream fed block by block (audioBlockSamples), then finished.
std::vector<HeardSound> listenInBlocks(const sound::StereoSignal& signal, const sound::MicrophonePair& pair,
                                       const sound::LocaliserSettings& settings = {});

/// What a scene's source is: a synthesised sound, or a recorded one (speech) placed as it is.
struct SceneSound {
  sound::SoundKind kind = sound::SoundKind::kClap;
  std::optional<std::vector<double>> recorded;  ///< one channel at the microphones' rate
  std::string name = "clap";
};

/// The names sceneSound takes: clap, snap, whistle, speech.
const std::vector<std::string>& sceneSoundNames();

/// The sound named `name` ("clap", "snap", "whistle" or "speech"). Speech is espeak-ng's sentence
/// made at run time; throws std::runtime_error with one line when espeak-ng is missing or fails.
SceneSound sceneSound(const std::string& name, double sample_rate_Hz);

struct SceneTrialSettings {
  double snr_dB = 10.0;
  double rt60_s = 0.3;
  double min_range_m = 3.0;  ///< the people throw from at least 3 m (thesis §6.2's far field)
  double max_range_m = 6.0;
  /// A room that holds every source 6 m around the robot in its middle, a metre from the walls.
  Eigen::Vector3d room_size_m = Eigen::Vector3d(14.0, 14.0, 3.5);
  double base_to_yaw_m = 0.7798;
};

/// When a scene's sound starts: after the localiser's warm-up (0.5 s) and the filter's first frames.
inline constexpr double kSceneSoundStart_s = 0.7;

/// The two microphones' signals of `sound` made at `source_in_base_m` (base frame W) with the robot
/// turned to `yaw_rad`, starting at kSceneSoundStart_s, in the room of `settings` (the robot in its
/// middle), the scene lasting until the reverberation has died away.
sound::StereoSignal renderSceneSound(const sound::MicrophonePair& pair, const SceneSound& sound,
                                     const SceneTrialSettings& settings, const Eigen::Vector3d& source_in_base_m,
                                     double yaw_rad, std::uint64_t seed);

/// The direct sound's arrival at the nearer microphone, s from the scene's start.
double directArrival_s(const sound::MicrophonePair& pair, const SceneTrialSettings& settings,
                       const Eigen::Vector3d& source_in_base_m, double yaw_rad);

/// One scene and what the localiser made of it. Angles are eq. (6.1)'s, from the broadside: two
/// microphones fold a source behind onto the front, so the truth is folded alike (the front/back
/// decision needs a turn: `doggy react`).
struct SceneTrial {
  int index = 0;
  double yaw_rad = 0.0;
  double range_m = 0.0;
  double truth_bearing_rad = 0.0;  ///< in the yaw body frame, from the pair's centre
  double truth_angle_rad = 0.0;    ///< from the broadside, folded to [−π/2, π/2]
  bool behind = false;             ///< the source is behind the broadside
  bool detected = false;
  sound::DirectionEstimate estimate;  ///< the first onset's (the sound's own; later ones are echoes)
  int onsets = 0;
  double error_rad = 0.0;           ///< |estimate − truth| of the angles (NaN when not detected)
  double audio_s = 0.0;             ///< the scene's length
  double processing_s = 0.0;        ///< wall-clock time of the localiser alone
};

/// Trial `index` of the scenes of `seed`: the same numbers on every platform.
SceneTrial runSceneTrial(const sound::MicrophonePair& pair, const SceneSound& sound, const SceneTrialSettings& settings,
                         std::uint64_t seed, int index);

struct SceneStatistics {
  int trials = 0;
  int detected = 0;
  double median_angle_error_rad = 0.0;  ///< over the detected (lowerQuantile's convention)
  double p90_angle_error_rad = 0.0;
  double outlier_rate_10deg = 0.0;      ///< of the detected, the share more than 10° off
  double detected_rate = 0.0;
  double realtime_factor = 0.0;         ///< audio seconds per second of processing
};
SceneStatistics sceneStatistics(const std::vector<SceneTrial>& trials);

}  // namespace doggy::experiments
