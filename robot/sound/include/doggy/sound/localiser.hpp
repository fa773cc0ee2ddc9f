#pragma once
// The localisation chain of thesis §6.2 on a two-channel stream: a frequency-learning filter on
// each channel and the onset detector on the sum of their energies; at each onset a window of
// both channels from just before the sound's start through GCC-PHAT (weighted by the filters'
// gains, so what is always heard does not pull the peak); the delay through eq. (6.1).
// docs/sound.md.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "doggy/sound/frequency_learning.hpp"
#include "doggy/sound/gcc_phat.hpp"
#include "doggy/sound/microphone_geometry.hpp"

namespace doggy::sound {

struct LocaliserSettings {
  FrequencyLearningSettings filter;
  OnsetSettings onset;
  double window_s = 0.03;  ///< the direct sound and the earliest reflections, before the reverberation builds up
  double lead_s = 0.002;   ///< the window starts this long before the sound's estimated start
  /// The sound's start within the onset frame: the first block of this length whose energy is
  /// kStartRatio times the energy before the frame.
  double start_block_s = 0.0025;
  SubsampleMethod subsample = SubsampleMethod::kBandLimited;
  bool weight_by_learned_gains = true;
};

/// One localised sound.
struct DirectionEstimate {
  double onset_time_s = 0.0;        ///< the estimated start of the sound, from the stream's start
  double delay_s = 0.0;             ///< right − left arrival
  double angle_rad = 0.0;           ///< eq. (6.1): from the broadside, positive toward the left
  double body_bearing_rad = 0.0;    ///< the front candidate in the yaw body frame (broadside + α)
  double confidence = 0.0;          ///< GCC-PHAT's 1 − second / first peak
  double peak_height = 0.0;         ///< GCC-PHAT's normalised peak (1: a pure delay)
  double level_above_floor_dB = 0.0;  ///< the onset frame against the noise floor
};

class Localiser {
 public:
  explicit Localiser(const MicrophonePair& pair, const LocaliserSettings& settings = {});

  /// Appends samples of both channels (equal sizes; std::invalid_argument otherwise) and returns
  /// the sounds localised now (an onset waits until its window is complete).
  std::vector<DirectionEstimate> push(std::span<const double> left, std::span<const double> right);
  /// At the end of the stream: the onsets whose window is cut short, localised on what there is.
  std::vector<DirectionEstimate> finish();

 private:
  struct PendingOnset {
    std::int64_t window_start = 0;  // absolute sample index
    std::vector<double> weights;     // GCC-PHAT bin weights at the onset
    double level_above_floor_dB = 0.0;
  };
  void detectOnsets();
  PendingOnset onsetAt(std::int64_t frame_start) const;
  std::int64_t soundStart(std::int64_t frame_start) const;
  std::vector<DirectionEstimate> localiseReady(bool at_end);
  DirectionEstimate localise(const PendingOnset& onset, std::size_t samples);
  double energyOf(std::int64_t start, std::size_t count) const;
  void trim();

  MicrophonePair pair_;
  LocaliserSettings settings_;
  FrequencyLearningFilter left_filter_;
  FrequencyLearningFilter right_filter_;
  OnsetDetector onsets_;
  std::size_t window_samples_;
  GccPhat gcc_;
  std::vector<double> left_;
  std::vector<double> right_;
  std::int64_t buffer_start_ = 0;  // absolute index of left_[0]
  std::int64_t next_frame_ = 0;
  std::vector<PendingOnset> pending_;
};

/// A whole recording at once.
std::vector<DirectionEstimate> localiseRecording(std::span<const double> left, std::span<const double> right,
                                                 const MicrophonePair& pair, const LocaliserSettings& settings = {});

}  // namespace doggy::sound
