// The localisation chain of robot/sound: eq. (6.1) and the pair's geometry, GCC-PHAT against
// delays made independently (sums of sinusoids evaluated at t and t − Δt), the frequency-learning
// filter, the onset detector, the localiser on a free-field pair, and front/back by turning.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "doggy/sound/frequency_learning.hpp"
#include "doggy/sound/gcc_phat.hpp"
#include "doggy/sound/localiser.hpp"
#include "doggy/sound/microphone_geometry.hpp"
#include "doggy/sound/random_stream.hpp"

namespace doggy::sound {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kSampleRate_Hz = 48000.0;
constexpr double kSpeed_mps = 343.2;

double degrees(double angle_rad) { return angle_rad * 180.0 / kPi; }
double radians(double angle_deg) { return angle_deg * kPi / 180.0; }

MicrophonePair thesisPair() {
  return {Eigen::Vector3d(0.05, 0.15, 0.25), Eigen::Vector3d(0.05, -0.15, 0.25), kSpeed_mps, kSampleRate_Hz};
}

/// A broadband signal as a sum of sinusoids (random amplitudes and phases, 100 Hz – 18 kHz),
/// evaluated exactly at any time: the delayed channel is the same sum at t − Δt, independent of
/// any FFT or interpolation in the code under test.
struct Sinusoids {
  std::vector<double> frequency_Hz, amplitude, phase_rad;
  explicit Sinusoids(std::uint64_t seed, int count = 300) {
    RandomStream random(seed);
    for (int index = 0; index < count; ++index) {
      frequency_Hz.push_back(random.uniform(100.0, 18000.0));
      amplitude.push_back(random.uniform(0.2, 1.0));
      phase_rad.push_back(random.uniform(0.0, 2.0 * kPi));
    }
  }
  double at(double time_s) const {
    double sum = 0.0;
    for (std::size_t k = 0; k < frequency_Hz.size(); ++k) {
      sum += amplitude[k] * std::cos(2.0 * kPi * frequency_Hz[k] * time_s + phase_rad[k]);
    }
    return sum;
  }
};

std::vector<double> sampled(const std::function<double(double)>& signal, std::size_t count, double delay_s = 0.0) {
  std::vector<double> values(count);
  for (std::size_t index = 0; index < count; ++index) {
    values[index] = signal(static_cast<double>(index) / kSampleRate_Hz - delay_s);
  }
  return values;
}

// --- eq. (6.1) and the geometry -----------------------------------------------------------------

TEST(SoundGeometry, Equation61AgainstHandValues) {
  const double d_m = 0.30;
  EXPECT_NEAR(angleFromDelay_rad(0.0, d_m, kSpeed_mps), 0.0, 1e-15);
  EXPECT_NEAR(angleFromDelay_rad(d_m / kSpeed_mps, d_m, kSpeed_mps), kPi / 2, 1e-12);    // end-fire, left
  EXPECT_NEAR(angleFromDelay_rad(-d_m / kSpeed_mps, d_m, kSpeed_mps), -kPi / 2, 1e-12);  // end-fire, right
  EXPECT_NEAR(angleFromDelay_rad(0.5 * d_m / kSpeed_mps, d_m, kSpeed_mps), kPi / 6, 1e-12);  // sin 30° = 1/2
  EXPECT_NEAR(angleFromDelay_rad(-std::sqrt(0.5) * d_m / kSpeed_mps, d_m, kSpeed_mps), -kPi / 4, 1e-12);
  // Clamped: noise may push a delay past d / c; the angle stays at ±90°, never NaN.
  EXPECT_EQ(angleFromDelay_rad(2.0 * d_m / kSpeed_mps, d_m, kSpeed_mps), kPi / 2);
  EXPECT_EQ(angleFromDelay_rad(-5.0 * d_m / kSpeed_mps, d_m, kSpeed_mps), -kPi / 2);
  for (const double angle_deg : {-80.0, -33.0, 0.0, 12.5, 61.0}) {
    const double delay_s = farFieldDelay_s(radians(angle_deg), d_m, kSpeed_mps);
    EXPECT_NEAR(degrees(angleFromDelay_rad(delay_s, d_m, kSpeed_mps)), angle_deg, 1e-10);
  }
}

TEST(SoundGeometry, BroadsideAndYawTurnTheMicrophones) {
  const MicrophonePair pair = thesisPair();
  EXPECT_NEAR(pair.distance_m(), 0.30, 1e-15);
  EXPECT_NEAR(pair.broadsideBearing_rad(), 0.0, 1e-15);
  EXPECT_NEAR(pair.maxDelay_s(), 0.30 / kSpeed_mps, 1e-18);
  const Eigen::Vector3d left_m = yawBodyToBase_m(pair.left_m, kPi / 2, 0.78);  // turned 90° left
  EXPECT_NEAR((left_m - Eigen::Vector3d(-0.15, 0.05, 1.03)).norm(), 0.0, 1e-12);
  MicrophonePair rotated = pair;  // the pair mounted facing left: broadside at +90°
  rotated.left_m = Eigen::Vector3d(-0.15, 0.0, 0.0);
  rotated.right_m = Eigen::Vector3d(0.15, 0.0, 0.0);
  EXPECT_NEAR(rotated.broadsideBearing_rad(), kPi / 2, 1e-12);
}

// The thesis: the far field (eq. (6.1)) holds for sources beyond about ten times d, errors below 5°.
TEST(SoundGeometry, FarFieldLimitAgainstTheExactDelay) {
  const MicrophonePair pair = thesisPair();
  const double height_m = 0.25 + 0.78;  // the microphones' height: no elevation
  double previous_error_deg = 1e9;
  for (const double distance_in_d : {3.0, 10.0, 30.0, 100.0}) {
    double worst_deg = 0.0;
    for (double bearing_deg = -80.0; bearing_deg <= 80.0; bearing_deg += 5.0) {
      // From the pair's centre (0.05, 0, …) in the body frame, yaw 0.
      const double range_m = distance_in_d * pair.distance_m();
      const Eigen::Vector3d source_m(0.05 + range_m * std::cos(radians(bearing_deg)),
                                     range_m * std::sin(radians(bearing_deg)), height_m);
      const double angle_rad =
          angleFromDelay_rad(exactDelay_s(pair, source_m, 0.0, 0.78), pair.distance_m(), kSpeed_mps);
      worst_deg = std::max(worst_deg, std::abs(degrees(angle_rad) - bearing_deg));
    }
    std::printf("far field: source at %.0f d, worst angle error %.3f deg\n", distance_in_d, worst_deg);
    EXPECT_LT(worst_deg, previous_error_deg);
    previous_error_deg = worst_deg;
    if (distance_in_d >= 10.0) {
      EXPECT_LT(worst_deg, 5.0);
    }
    if (distance_in_d >= 100.0) {
      EXPECT_LT(worst_deg, 0.1);
    }
  }
}

// Two microphones hear a source and its mirror image across their axis alike. Turning toward the
// first estimate and measuring again tells which it was.
TEST(SoundGeometry, FrontBackResolvedByTurningAndMeasuringAgain) {
  const MicrophonePair pair = thesisPair();
  const double margin_rad = radians(5.0);
  for (const double true_bearing_deg : {40.0, -25.0, 150.0, -120.0, 95.0}) {
    SCOPED_TRACE(true_bearing_deg);
    const Eigen::Vector3d source_m(6.0 * std::cos(radians(true_bearing_deg)), 6.0 * std::sin(radians(true_bearing_deg)),
                                   1.03);
    const double first_yaw_rad = 0.0;
    const double first_angle_rad = angleFromDelay_rad(exactDelay_s(pair, source_m, first_yaw_rad, 0.78),
                                                      pair.distance_m(), kSpeed_mps);
    // The command turns toward the front candidate, then measures again.
    const double second_yaw_rad = bearingCandidates(first_angle_rad, first_yaw_rad, 0.0).front_rad;
    const double second_angle_rad = angleFromDelay_rad(exactDelay_s(pair, source_m, second_yaw_rad, 0.78),
                                                       pair.distance_m(), kSpeed_mps);
    const FrontBackDecision decision =
        resolveFrontBack(first_angle_rad, first_yaw_rad, second_angle_rad, second_yaw_rad, 0.0, margin_rad);
    EXPECT_TRUE(decision.resolved);
    EXPECT_EQ(decision.front_at_first, std::abs(true_bearing_deg) < 90.0);
    EXPECT_NEAR(degrees(wrapAngle_rad(decision.bearing_rad - radians(true_bearing_deg))), 0.0, 1.0);
  }
  // Without a turn both hypotheses fit equally: not resolved, and said so.
  const FrontBackDecision unturned = resolveFrontBack(radians(30.0), 0.0, radians(30.0), 0.0, 0.0, margin_rad);
  EXPECT_FALSE(unturned.resolved);
}

// --- GCC-PHAT -------------------------------------------------------------------------------------

TEST(SoundGccPhat, RecoversIntegerAndFractionalDelays) {
  const Sinusoids signal(11);
  const std::size_t frame = 2048;
  const double max_delay_s = 0.30 / kSpeed_mps;  // 42 samples
  GccPhat band_limited(frame, kSampleRate_Hz, max_delay_s, SubsampleMethod::kBandLimited);
  GccPhat parabolic(frame, kSampleRate_Hz, max_delay_s, SubsampleMethod::kParabolic);
  double worst_band_limited = 0.0, worst_parabolic = 0.0;
  for (const double delay_samples : {0.0, 3.0, -7.0, 41.0, 0.5, 2.3, -5.71, 10.25, -33.9}) {
    const double delay_s = delay_samples / kSampleRate_Hz;
    const auto at = [&signal](double t) { return signal.at(t); };
    const std::vector<double> left = sampled(at, frame);
    const std::vector<double> right = sampled(at, frame, delay_s);
    const DelayEstimate exact = band_limited.estimate(left, right);
    const DelayEstimate vertex = parabolic.estimate(left, right);
    worst_band_limited = std::max(worst_band_limited, std::abs(exact.delay_s - delay_s) * kSampleRate_Hz);
    worst_parabolic = std::max(worst_parabolic, std::abs(vertex.delay_s - delay_s) * kSampleRate_Hz);
    EXPECT_GT(exact.peak_height, 0.85) << delay_samples;
    EXPECT_GT(exact.confidence, 0.5) << delay_samples;
  }
  std::printf("GCC-PHAT worst error: band-limited %.4f samples, parabolic %.4f samples\n", worst_band_limited,
              worst_parabolic);
  EXPECT_LT(worst_band_limited, 0.05);  // ≪ 1 sample
  EXPECT_LT(worst_parabolic, 0.25);
  EXPECT_LT(worst_band_limited, worst_parabolic);
}

TEST(SoundGccPhat, PureIntegerDelayPeaksAtOneAndLagsStayPhysical) {
  const Sinusoids signal(12);
  const std::size_t frame = 1024;
  const double max_delay_s = 20.0 / kSampleRate_Hz;
  GccPhat gcc(frame, kSampleRate_Hz, max_delay_s);
  const auto at = [&signal](double t) { return signal.at(t); };
  // A circular shift is a pure delay for the zero-padded correlation only at lags it can see:
  // the copy shifted by whole samples within the frame gives a peak near 1.
  std::vector<double> left = sampled(at, frame);
  std::vector<double> right(frame, 0.0);
  for (std::size_t index = 5; index < frame; ++index) right[index] = left[index - 5];
  const DelayEstimate five = gcc.estimate(left, right);
  EXPECT_NEAR(five.delay_s * kSampleRate_Hz, 5.0, 0.02);
  EXPECT_NEAR(gcc.correlationAt(five.delay_s * kSampleRate_Hz), five.peak_height, 1e-12);
  EXPECT_GT(five.peak_height, 0.9);
  // A delay beyond d / c (60 samples) cannot be: the answer stays within the physical window.
  const DelayEstimate beyond = gcc.estimate(left, sampled(at, frame, 60.0 / kSampleRate_Hz));
  EXPECT_LE(std::abs(beyond.delay_s), max_delay_s);
  EXPECT_LT(beyond.peak_height, five.peak_height);
}

TEST(SoundGccPhat, ConfidenceSeparatesAPeakFromUnrelatedChannels) {
  RandomStream random(5);
  const std::size_t frame = 1440;
  std::vector<double> left(frame), right(frame);
  for (std::size_t index = 0; index < frame; ++index) {
    left[index] = random.normal();
    right[index] = random.normal();
  }
  GccPhat gcc(frame, kSampleRate_Hz, 0.30 / kSpeed_mps);
  const DelayEstimate unrelated = gcc.estimate(left, right);
  const Sinusoids signal(13);
  const auto at = [&signal](double t) { return signal.at(t); };
  const DelayEstimate related = gcc.estimate(sampled(at, frame), sampled(at, frame, 7.3 / kSampleRate_Hz));
  std::printf("GCC-PHAT confidence: related %.3f (peak %.3f), unrelated %.3f (peak %.3f)\n", related.confidence,
              related.peak_height, unrelated.confidence, unrelated.peak_height);
  EXPECT_GT(related.confidence, 0.7);
  EXPECT_LT(unrelated.confidence, 0.5);
  EXPECT_LT(unrelated.peak_height, 0.2);
}

TEST(SoundGccPhat, BadInputIsRefusedAndSilenceHasNoConfidence) {
  GccPhat gcc(256, kSampleRate_Hz, 0.001);
  const std::vector<double> silent(256, 0.0), shorter(100, 0.0), longer(300, 0.0);
  EXPECT_THROW(gcc.estimate(silent, shorter), std::invalid_argument);
  EXPECT_THROW(gcc.estimate(longer, longer), std::invalid_argument);
  EXPECT_THROW(gcc.estimate(silent, silent, std::vector<double>(3, 1.0)), std::invalid_argument);
  EXPECT_THROW(GccPhat(2, kSampleRate_Hz, 0.001), std::invalid_argument);
  const DelayEstimate none = gcc.estimate(silent, silent);
  EXPECT_EQ(none.confidence, 0.0);
  EXPECT_EQ(none.delay_s, 0.0);
}

// --- the frequency-learning filter and the onset detector ----------------------------------------

/// A clap-like burst: the broadband sum under a 0.5 ms rise and a 7 ms decay, 0 before `start_s`.
double burstAt(const Sinusoids& sum, double time_s, double start_s, double peak) {
  const double since_s = time_s - start_s;
  if (since_s < 0.0 || since_s > 0.06) return 0.0;
  const double envelope = since_s < 0.0005 ? since_s / 0.0005 : std::exp(-(since_s - 0.0005) / 0.007);
  return peak * envelope * sum.at(time_s) / std::sqrt(0.5 * 0.36 * static_cast<double>(sum.frequency_Hz.size()));
}

TEST(SoundFrequencyLearning, SuppressesAConstantToneButNotAClap) {
  FrequencyLearningFilter filter(kSampleRate_Hz);
  RandomStream random(21);
  const Sinusoids clap(22);
  const double tone_Hz = 1500.0, clap_start_s = 6.0;
  const std::size_t hop = filter.hopSamples();
  const auto frames = static_cast<std::size_t>(7.0 * kSampleRate_Hz) / hop - 1;
  const std::size_t tone_bin = static_cast<std::size_t>(std::lround(tone_Hz / filter.binFrequency_Hz(1)));
  double tone_gain_before_clap = 1.0, quiet_energy = 0.0, clap_energy = 0.0, clap_band_gain = 0.0;
  std::vector<double> signal((frames + 1) * hop);
  for (std::size_t index = 0; index < signal.size(); ++index) {
    const double time_s = static_cast<double>(index) / kSampleRate_Hz;
    signal[index] = std::sin(2.0 * kPi * tone_Hz * time_s) + 0.01 * random.normal() + burstAt(clap, time_s, clap_start_s, 1.0);
  }
  for (std::size_t frame = 0; frame < frames; ++frame) {
    const double energy = filter.process(std::span<const double>(signal.data() + frame * hop, filter.frameSamples()));
    const double frame_start_s = static_cast<double>(frame * hop) / kSampleRate_Hz;
    if (frame_start_s < clap_start_s - 0.1 && frame_start_s > clap_start_s - 0.2) {
      tone_gain_before_clap = filter.gains()[tone_bin];
      quiet_energy = std::max(quiet_energy, energy);
    }
    if (frame_start_s <= clap_start_s && frame_start_s + 0.0107 > clap_start_s) {  // the frame the clap starts in the middle of
      clap_energy = energy;
      double sum = 0.0;
      int count = 0;
      for (std::size_t bin = 0; bin < filter.bins(); ++bin) {
        const double f_Hz = filter.binFrequency_Hz(bin);
        if (f_Hz > 500.0 && f_Hz < 12000.0 && std::abs(f_Hz - tone_Hz) > 200.0) {
          sum += filter.gains()[bin];
          ++count;
        }
      }
      clap_band_gain = sum / count;
    }
  }
  std::printf("frequency learning: tone gain %.3f, clap band gain %.3f, clap/quiet energy %.1f dB\n",
              tone_gain_before_clap, clap_band_gain, energyLevel_dB(clap_energy) - energyLevel_dB(quiet_energy));
  EXPECT_LE(tone_gain_before_clap, 0.11);  // damped to the floor g_min = 0.1
  EXPECT_GT(clap_band_gain, 0.9);
  // The tone is 100 times the clap's amplitude per sinusoid in its bin and still the clap stands
  // out of the filtered energy by more than the onset threshold.
  EXPECT_GT(energyLevel_dB(clap_energy) - energyLevel_dB(quiet_energy), 10.0);
}

/// Onsets of white noise of unit variance with claps (peak `clap_peak`) at `clap_times_s`.
std::vector<double> onsetTimes(const std::vector<double>& clap_times_s, double clap_peak, double duration_s,
                               std::uint64_t seed) {
  RandomStream random(seed);
  const Sinusoids clap(seed + 1);
  std::vector<double> signal(static_cast<std::size_t>(duration_s * kSampleRate_Hz));
  for (std::size_t index = 0; index < signal.size(); ++index) {
    const double time_s = static_cast<double>(index) / kSampleRate_Hz;
    signal[index] = random.normal();
    for (const double start_s : clap_times_s) signal[index] += burstAt(clap, time_s, start_s, clap_peak);
  }
  FrequencyLearningFilter filter(kSampleRate_Hz);
  OnsetDetector detector(static_cast<double>(filter.hopSamples()) / kSampleRate_Hz);
  std::vector<double> onsets;
  for (std::size_t start = 0; start + filter.frameSamples() <= signal.size(); start += filter.hopSamples()) {
    const double energy = filter.process(std::span<const double>(signal.data() + start, filter.frameSamples()));
    const double time_s = static_cast<double>(start) / kSampleRate_Hz;
    if (detector.update(energy, time_s)) onsets.push_back(time_s);
  }
  return onsets;
}

TEST(SoundOnsetDetection, FindsClapsInNoiseAndIgnoresStationaryNoise) {
  EXPECT_TRUE(onsetTimes({}, 0.0, 6.0, 31).empty()) << "stationary noise gave an onset";
  // Claps whose peak is 10 times the noise's standard deviation (about 10 dB over their length).
  const std::vector<double> claps_s{1.0, 1.8, 3.05, 4.4};
  const std::vector<double> found = onsetTimes(claps_s, 10.0, 5.0, 32);
  ASSERT_EQ(found.size(), claps_s.size());
  for (std::size_t index = 0; index < claps_s.size(); ++index) {
    // The onset frame (21 ms, hop 10.7 ms) holds the clap's start.
    EXPECT_NEAR(found[index], claps_s[index] - 0.01, 0.012) << index;
  }
}

TEST(SoundOnsetDetection, FloorFollowsALouderSceneWithoutEndlessOnsets) {
  OnsetDetector detector(0.01);
  int onsets = 0;
  for (int frame = 0; frame < 1000; ++frame) {  // 10 s; 20 dB louder from 3 s on
    if (detector.update(frame < 300 ? 1.0 : 100.0, 0.01 * frame)) ++onsets;
  }
  EXPECT_EQ(onsets, 1);  // the step itself is a sound, once; then the new level is learned
  EXPECT_NEAR(detector.floorLevel_dB(), 20.0, 0.1);
}

// --- the localiser on a free-field pair ----------------------------------------------------------

TEST(SoundLocaliser, FreeFieldClapsAtKnownAngles) {
  const MicrophonePair pair = thesisPair();
  const std::vector<double> angles_deg{-60.0, -20.0, 5.0, 35.0, 70.0};
  const Sinusoids clap(41);
  RandomStream random(42);
  const double duration_s = 1.0 + 0.5 * static_cast<double>(angles_deg.size());
  std::vector<double> left(static_cast<std::size_t>(duration_s * kSampleRate_Hz)), right(left.size());
  for (std::size_t index = 0; index < left.size(); ++index) {
    const double time_s = static_cast<double>(index) / kSampleRate_Hz;
    left[index] = 0.05 * random.normal();
    right[index] = 0.05 * random.normal();
    for (std::size_t k = 0; k < angles_deg.size(); ++k) {
      const double start_s = 1.0 + 0.5 * static_cast<double>(k);
      const double delay_s = farFieldDelay_s(radians(angles_deg[k]), pair.distance_m(), kSpeed_mps);
      left[index] += burstAt(clap, time_s, start_s, 1.0);
      right[index] += burstAt(clap, time_s - delay_s, start_s, 1.0);
    }
  }
  // In blocks of 10 ms, as a live stream comes.
  Localiser localiser(pair);
  std::vector<DirectionEstimate> estimates;
  for (std::size_t start = 0; start < left.size(); start += 480) {
    const std::size_t count = std::min<std::size_t>(480, left.size() - start);
    const auto found = localiser.push(std::span(left).subspan(start, count), std::span(right).subspan(start, count));
    estimates.insert(estimates.end(), found.begin(), found.end());
  }
  const auto rest = localiser.finish();
  estimates.insert(estimates.end(), rest.begin(), rest.end());
  ASSERT_EQ(estimates.size(), angles_deg.size());
  for (std::size_t k = 0; k < angles_deg.size(); ++k) {
    EXPECT_NEAR(degrees(estimates[k].angle_rad), angles_deg[k], 0.3) << k;
    EXPECT_NEAR(estimates[k].onset_time_s, 1.0 + 0.5 * static_cast<double>(k), 0.005) << k;
    EXPECT_GT(estimates[k].confidence, 0.5);
    EXPECT_NEAR(estimates[k].body_bearing_rad, estimates[k].angle_rad, 1e-12);  // broadside 0
  }
  // The whole recording at once gives the same estimates as the stream.
  const std::vector<DirectionEstimate> at_once = localiseRecording(left, right, pair);
  ASSERT_EQ(at_once.size(), estimates.size());
  for (std::size_t k = 0; k < at_once.size(); ++k) EXPECT_NEAR(at_once[k].delay_s, estimates[k].delay_s, 1e-12);
  EXPECT_THROW(localiser.push(left, std::span(right).first(10)), std::invalid_argument);
  MicrophonePair coincident = pair;
  coincident.right_m = coincident.left_m;
  EXPECT_THROW(Localiser{coincident}, std::invalid_argument);
  MicrophonePair no_air = pair;
  no_air.speed_of_sound_mps = 0.0;
  EXPECT_THROW(Localiser{no_air}, std::invalid_argument);
}

// A sound whose energy lies near 1.25 kHz, from the side with Δt = 0.4 ms: the channels' mean
// cancels it (|cos(π f Δt)| ≤ 0.43 in its band), each channel alone does not. The detector hears
// the channels, not their mean, so it is found and localised.
TEST(SoundLocaliser, ASoundTheChannelsMeanWouldCancelIsFound) {
  const MicrophonePair pair = thesisPair();
  const double delay_s = 0.0004, start_s = 1.0;
  Sinusoids band(51, 60);
  RandomStream pick(52);
  for (double& frequency_Hz : band.frequency_Hz) frequency_Hz = pick.uniform(900.0, 1600.0);
  RandomStream random(53);
  std::vector<double> left(static_cast<std::size_t>(1.5 * kSampleRate_Hz)), right(left.size());
  for (std::size_t index = 0; index < left.size(); ++index) {
    const double time_s = static_cast<double>(index) / kSampleRate_Hz;
    left[index] = 0.05 * random.normal() + burstAt(band, time_s, start_s, 0.13);
    right[index] = 0.05 * random.normal() + burstAt(band, time_s - delay_s, start_s, 0.13);
  }
  std::vector<double> mean(left.size());
  for (std::size_t index = 0; index < left.size(); ++index) mean[index] = 0.5 * (left[index] + right[index]);
  // The premise: the mean alone (both channels equal to it) gives no onset.
  EXPECT_TRUE(localiseRecording(mean, mean, pair).empty());
  const std::vector<DirectionEstimate> estimates = localiseRecording(left, right, pair);
  ASSERT_EQ(estimates.size(), 1u);
  // A 700 Hz band 14 dB above the noise: PHAT whitens the noise outside the band too, so the
  // delay is a few degrees off (66 µs), not the broadband claps' tenth of a degree.
  EXPECT_NEAR(estimates[0].delay_s, delay_s, 1e-4);
  EXPECT_GT(estimates[0].level_above_floor_dB, 10.0);
  EXPECT_NEAR(estimates[0].onset_time_s, start_s, 0.005);
}

}  // namespace
}  // namespace doggy::sound
