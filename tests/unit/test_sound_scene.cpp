// The synthetic scenes of robot/sound: the absorption from RT60, the image-source model against
// its closed form (direct path delay and 1/(4πr), a first-order image) and against the requested
// RT60 (Schroeder's backward integral), the scene's convolution against the sum of responses,
// the diffuse noise's coherence and the SNR, determinism, resampling against an analytic sine,
// WAV files and their refusals, speech from espeak-ng, and the statistics over reverberant
// noisy claps.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include <sndfile.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "doggy/robot/parameters.hpp"
#include "doggy/sound/localiser.hpp"
#include "doggy/sound/random_stream.hpp"
#include "doggy/sound/room.hpp"
#include "doggy/sound/scene.hpp"
#include "doggy/sound/wav_file.hpp"

namespace doggy::sound {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kSampleRate_Hz = 48000.0;
constexpr double kSpeed_mps = 343.2;

double degrees(double angle_rad) { return angle_rad * 180.0 / kPi; }
double radians(double angle_deg) { return angle_deg * kPi / 180.0; }

/// The shipped parameter file's pair: the statistics run on what the robot is said to carry.
MicrophonePair shippedPair() {
  const robot::RobotParameters parameters = robot::loadParameters(robot::defaultParameterFile());
  return microphonePair(parameters.requireMicrophones("doggy.yaml", "the sound tests"));
}

SceneSettings sceneSettings() {
  SceneSettings settings;
  settings.room = {Eigen::Vector3d(10.0, 8.0, 3.0), 0.3};
  settings.robot_base_m = Eigen::Vector3d(5.0, 4.0, 0.0);
  settings.duration_s = 1.0;
  return settings;
}

// Built twice: the default suite, and with DOGGY_SOUND_SLOW_TESTS only the 300-scene statistics
// (test_sound_scene_slow, label slow).
#ifndef DOGGY_SOUND_SLOW_TESTS

ImageSourceSettings imageSettings() {
  ImageSourceSettings settings;
  settings.speed_of_sound_mps = kSpeed_mps;
  settings.sample_rate_Hz = kSampleRate_Hz;
  return settings;
}

std::filesystem::path temporaryFile(const std::string& name) {
  const auto* test = ::testing::UnitTest::GetInstance()->current_test_info();
  return std::filesystem::temp_directory_path() /
         (std::string("doggy_sound_") + test->name() + "_" + std::to_string(::getpid()) + "_" + name);
}

// --- the room ------------------------------------------------------------------------------------

TEST(SoundRoom, AbsorptionFromRt60BySabineAndEyring) {
  const ShoeboxRoom room{Eigen::Vector3d(8.0, 6.0, 3.0), 0.3};
  const double volume_m3 = 144.0, surface_m2 = 2.0 * (48.0 + 24.0 + 18.0);
  const double sabine = sabineAbsorption(room);
  EXPECT_NEAR(sabine, 0.161 * volume_m3 / (surface_m2 * 0.3), 1e-15);
  // Eyring's α gives back the RT60 through its own formula, and agrees with Sabine's when small.
  const double eyring = eyringAbsorption(room);
  EXPECT_NEAR(0.161 * volume_m3 / (-surface_m2 * std::log(1.0 - eyring)), 0.3, 1e-12);
  const double live = eyringAbsorption({room.size_m, 5.0});
  EXPECT_NEAR(live / sabineAbsorption({room.size_m, 5.0}), 1.0, 0.02);
  EXPECT_LT(eyring, sabine);
  EXPECT_NEAR(reflectionCoefficient(eyring), std::sqrt(1.0 - eyring), 1e-15);
  EXPECT_THROW(sabineAbsorption({room.size_m, 0.01}), std::invalid_argument);  // drier than α = 1
  EXPECT_THROW(eyringAbsorption({room.size_m, -1.0}), std::invalid_argument);
}

TEST(SoundImageSources, DirectPathDelayAndInverseDistanceAttenuation) {
  const ShoeboxRoom room{Eigen::Vector3d(8.0, 6.0, 3.0), 0.3};
  ImageSourceSettings settings = imageSettings();
  settings.max_order = 0;  // the direct path alone, the pure image sum (no high-pass)
  settings.high_pass_Hz = 0.0;
  const Eigen::Vector3d source_m(1.3, 2.1, 1.4), receiver_m(4.7, 3.3, 1.0);
  const std::vector<double> response = roomImpulseResponse(room, source_m, receiver_m, settings);
  const double distance_m = (source_m - receiver_m).norm();
  double sum = 0.0, moment = 0.0;
  for (std::size_t n = 0; n < response.size(); ++n) {
    sum += response[n];
    moment += static_cast<double>(n) * response[n];
  }
  // The kernel's taps sum to its DC gain ≈ 1 and are symmetric about the delay: the taps' sum is
  // the amplitude 1/(4πr), their centroid the delay r/c in samples.
  EXPECT_NEAR(sum * 4.0 * kPi * distance_m, 1.0, 0.01);
  EXPECT_NEAR(moment / sum, distance_m / kSpeed_mps * kSampleRate_Hz, 0.05);
}

TEST(SoundImageSources, FirstOrderFloorImage) {
  const ShoeboxRoom room{Eigen::Vector3d(20.0, 20.0, 3.0), 0.5};
  ImageSourceSettings settings = imageSettings();
  settings.max_order = 1;
  settings.high_pass_Hz = 0.0;
  // Source and receiver 1 m above the floor, 0.5 m below a 3 m ceiling … far from the side walls:
  // the floor image (mirrored at z = 0) is the first reflection, 2.53 ms after the direct sound.
  const Eigen::Vector3d source_m(10.0, 10.0, 1.0), receiver_m(11.0, 10.0, 1.0);
  const std::vector<double> response = roomImpulseResponse(room, source_m, receiver_m, settings);
  const double floor_path_m = std::hypot(1.0, 2.0);
  const double floor_delay_samples = floor_path_m / kSpeed_mps * kSampleRate_Hz;
  const double direct_delay_samples = 1.0 / kSpeed_mps * kSampleRate_Hz;
  const auto window_start = static_cast<std::size_t>(std::lround(0.5 * (floor_delay_samples + direct_delay_samples)));
  double sum = 0.0;
  for (std::size_t n = window_start; n < static_cast<std::size_t>(floor_delay_samples + 20.0); ++n) sum += response[n];
  const double beta = imageSourceReflectionCoefficient(room, kSpeed_mps);
  // The direct kernel's tail reaches into the window a little: 3 % tolerance.
  EXPECT_NEAR(sum / (beta / (4.0 * kPi * floor_path_m)), 1.0, 0.03);
}

TEST(SoundImageSources, EnergyDecayMatchesTheRequestedRt60) {
  for (const double rt60_s : {0.3, 0.5}) {
    const ShoeboxRoom room{Eigen::Vector3d(8.0, 6.0, 3.0), rt60_s};
    const Eigen::Vector3d source_m(2.0, 4.5, 1.5), receiver_m(5.5, 2.0, 1.2);
    const auto direct = static_cast<std::size_t>((source_m - receiver_m).norm() / kSpeed_mps * kSampleRate_Hz);
    ImageSourceSettings settings = imageSettings();
    const double measured_s =
        schroederReverberationTime_s(roomImpulseResponse(room, source_m, receiver_m, settings), kSampleRate_Hz, direct);
    settings.absorption = AbsorptionRule::kEyring;
    settings.length_s = 1.5 * rt60_s;  // Eyring's walls decay slower: a response long enough for T20
    const double eyring_s =
        schroederReverberationTime_s(roomImpulseResponse(room, source_m, receiver_m, settings), kSampleRate_Hz, direct);
    std::printf("image sources: RT60 requested %.2f s, Schroeder T20 %.3f s (walls by Eyring's formula: %.3f s)\n",
                rt60_s, measured_s, eyring_s);
    EXPECT_NEAR(measured_s / rt60_s, 1.0, 0.1);
    // The diffuse-field formula underestimates a box's late decay (room.hpp): documented, checked.
    EXPECT_GT(eyring_s / rt60_s, 1.2);
  }
  // The direction average starts at the diffuse-field rate: its β never exceeds Eyring's.
  const ShoeboxRoom cube{Eigen::Vector3d(5.0, 5.0, 5.0), 0.4};
  EXPECT_LT(imageSourceReflectionCoefficient(cube, kSpeed_mps), reflectionCoefficient(eyringAbsorption(cube)));
}

TEST(SoundSchroeder, ExponentialDecayGivesItsRt60) {
  // h(t) = e^{−t/τ}·noise decays at 20 log10(e)/τ dB/s: RT60 = 3 ln(10) τ.
  RandomStream random(3);
  const double tau_s = 0.05;
  std::vector<double> response(static_cast<std::size_t>(1.5 * kSampleRate_Hz));
  for (std::size_t n = 0; n < response.size(); ++n) {
    response[n] = std::exp(-static_cast<double>(n) / kSampleRate_Hz / tau_s) * random.normal();
  }
  EXPECT_NEAR(schroederReverberationTime_s(response, kSampleRate_Hz, 0) / (3.0 * std::log(10.0) * tau_s), 1.0, 0.03);
}

// --- the scene ------------------------------------------------------------------------------------

TEST(SoundScene, SourcesAreConvolvedWithTheRoomResponse) {
  const MicrophonePair pair = shippedPair();
  SceneSettings settings = sceneSettings();
  settings.yaw_rad = 0.4;
  const Eigen::Vector3d source_m(7.0, 6.5, 1.4);
  const std::vector<double> signal{1.0, -0.5, 0.25};
  const SceneSource sources[] = {{signal, source_m, 0.1}};
  const StereoSignal scene = renderScene(sources, pair, settings, 1);
  const Eigen::Vector3d left_m =
      baseToRoom_m(yawBodyToBase_m(pair.left_m, settings.yaw_rad, settings.base_to_yaw_m), settings);
  ImageSourceSettings image = settings.image_sources;
  image.speed_of_sound_mps = pair.speed_of_sound_mps;
  image.sample_rate_Hz = pair.sample_rate_Hz;
  const std::vector<double> response = roomImpulseResponse(settings.room, source_m, left_m, image);
  const std::size_t start = 4800;  // 0.1 s
  double worst = 0.0, largest = 0.0;
  for (std::size_t n = 0; n < response.size(); ++n) {  // direct convolution against the FFT one
    double expected = 0.0;
    for (std::size_t k = 0; k < signal.size() && k <= n; ++k) expected += signal[k] * response[n - k];
    worst = std::max(worst, std::abs(scene.left[start + n] - expected));
    largest = std::max(largest, std::abs(expected));
  }
  EXPECT_LT(worst, 1e-12 * std::max(1.0, largest * 1e3));
  EXPECT_EQ(scene.left[start - 1], 0.0);  // nothing before the source starts (no noise asked for)
}

TEST(SoundScene, SnrIsTheRequestedOneAndSeedsRepeat) {
  const MicrophonePair pair = shippedPair();
  SceneSettings settings = sceneSettings();
  const SceneSource sources[] = {{synthesiseSound(SoundKind::kClap, kSampleRate_Hz, 5), {7.0, 5.0, 1.3}, 0.3}};
  const StereoSignal clean = renderScene(sources, pair, settings, 9);
  settings.snr_dB = 10.0;
  const StereoSignal noisy = renderScene(sources, pair, settings, 9);
  const StereoSignal again = renderScene(sources, pair, settings, 9);
  const StereoSignal other = renderScene(sources, pair, settings, 10);
  EXPECT_EQ(noisy.left, again.left);
  EXPECT_EQ(noisy.right, again.right);
  EXPECT_NE(noisy.left, other.left);
  // The clap's direct sound is on from its arrival for its length: its power there against the
  // power of what the noise added everywhere.
  const Eigen::Vector3d left_m = baseToRoom_m(yawBodyToBase_m(pair.left_m, 0.0, settings.base_to_yaw_m), settings);
  const auto arrival = static_cast<std::size_t>(std::lround(
      (0.3 + (sources[0].position_m - left_m).norm() / pair.speed_of_sound_mps) * kSampleRate_Hz));
  double signal_power = 0.0, noise_power = 0.0;
  for (std::size_t n = arrival; n < arrival + sources[0].signal.size(); ++n) signal_power += clean.left[n] * clean.left[n];
  signal_power /= static_cast<double>(sources[0].signal.size());
  for (std::size_t n = 0; n < clean.left.size(); ++n) noise_power += std::pow(noisy.left[n] - clean.left[n], 2);
  noise_power /= static_cast<double>(clean.left.size());
  EXPECT_NEAR(10.0 * std::log10(signal_power / noise_power), 10.0, 0.2);
}

TEST(SoundScene, DiffuseNoiseHasTheSphericalCoherence) {
  const double distance_m = 0.30;
  const std::size_t segment = 1024, segments = 300;
  const StereoSignal noise = diffuseNoise(segment * segments, distance_m, kSpeed_mps, kSampleRate_Hz, 4);
  for (const double frequency_Hz : {93.75, 562.5, 1031.25, 2812.5}) {  // bin centres of 1024 samples
    std::complex<double> cross = 0.0;
    double left_power = 0.0, right_power = 0.0;
    for (std::size_t s = 0; s < segments; ++s) {  // one DFT bin per segment, averaged (Welch)
      std::complex<double> left_bin = 0.0, right_bin = 0.0;
      for (std::size_t n = 0; n < segment; ++n) {
        const std::complex<double> turn = std::polar(1.0, -2.0 * kPi * frequency_Hz * static_cast<double>(n) / kSampleRate_Hz);
        left_bin += noise.left[s * segment + n] * turn;
        right_bin += noise.right[s * segment + n] * turn;
      }
      cross += right_bin * std::conj(left_bin);
      left_power += std::norm(left_bin);
      right_power += std::norm(right_bin);
    }
    const double kd = 2.0 * kPi * frequency_Hz / kSpeed_mps * distance_m;
    EXPECT_NEAR(cross.real() / std::sqrt(left_power * right_power), std::sin(kd) / kd, 0.1) << frequency_Hz;
  }
}

TEST(SoundScene, SynthesisedSoundsAreDeterministicAndShaped) {
  for (const SoundKind kind : {SoundKind::kClap, SoundKind::kSnap, SoundKind::kWhistle}) {
    const std::vector<double> first = synthesiseSound(kind, kSampleRate_Hz, 3);
    EXPECT_EQ(first, synthesiseSound(kind, kSampleRate_Hz, 3));
    EXPECT_NE(first, synthesiseSound(kind, kSampleRate_Hz, 4));
    double peak = 0.0;
    for (const double value : first) peak = std::max(peak, std::abs(value));
    EXPECT_NEAR(peak, 1.0, 1e-6);
  }
  EXPECT_LT(synthesiseSound(SoundKind::kSnap, kSampleRate_Hz, 1).size(), synthesiseSound(SoundKind::kClap, kSampleRate_Hz, 1).size());
  EXPECT_THROW(synthesiseSound(SoundKind::kClap, 100.0, 1), std::invalid_argument);
}

TEST(SoundResample, AnalyticSineAtTheNewRate) {
  for (const auto& [from_Hz, to_Hz] : {std::pair{44100.0, 48000.0}, std::pair{22050.0, 48000.0}, std::pair{48000.0, 16000.0}}) {
    const double tone_Hz = 1000.0;
    std::vector<double> input(static_cast<std::size_t>(0.2 * from_Hz));
    for (std::size_t n = 0; n < input.size(); ++n) input[n] = std::sin(2.0 * kPi * tone_Hz * static_cast<double>(n) / from_Hz + 0.3);
    const std::vector<double> output = resample(input, from_Hz, to_Hz);
    EXPECT_EQ(output.size(), static_cast<std::size_t>(std::floor(0.2 * to_Hz)));
    double worst = 0.0;
    for (std::size_t n = 200; n + 200 < output.size(); ++n) {  // away from the ends, where the kernel is cut
      worst = std::max(worst, std::abs(output[n] - std::sin(2.0 * kPi * tone_Hz * static_cast<double>(n) / to_Hz + 0.3)));
    }
    EXPECT_LT(worst, 2e-3) << from_Hz << " -> " << to_Hz;
  }
}

// --- WAV files -----------------------------------------------------------------------------------

void writeRaw(const std::filesystem::path& file, int channels, int rate_Hz, const std::vector<double>& interleaved,
              int format = SF_FORMAT_WAV | SF_FORMAT_PCM_16) {
  SF_INFO info{};
  info.channels = channels;
  info.samplerate = rate_Hz;
  info.format = format;
  SNDFILE* handle = sf_open(file.c_str(), SFM_WRITE, &info);
  ASSERT_NE(handle, nullptr);
  sf_writef_double(handle, interleaved.data(), static_cast<sf_count_t>(interleaved.size() / static_cast<std::size_t>(channels)));
  sf_close(handle);
}

std::string refusal(const std::filesystem::path& file) {
  try {
    readStereoWav(file, kSampleRate_Hz);
  } catch (const SoundFileError& error) {
    return error.what();
  }
  return "accepted";
}

void expectRefusal(const std::filesystem::path& file, const std::string& problem) {
  const std::string message = refusal(file);
  EXPECT_EQ(message.rfind(file.string() + ": ", 0), 0u) << message;
  EXPECT_NE(message.find(problem), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

TEST(SoundWavFile, RoundTripAndResamplingOfOtherRates) {
  StereoSignal signal{{0.125, -0.25, 0.375, 0.0, 0.5}, {0.0, 0.25, -0.125, 0.5, -0.5}, kSampleRate_Hz};
  const std::filesystem::path file = temporaryFile("pair.wav");
  writeStereoWav(file, signal);
  const StereoSignal read = readStereoWav(file, kSampleRate_Hz);
  EXPECT_EQ(read.left, signal.left);  // 32-bit float holds these exactly
  EXPECT_EQ(read.right, signal.right);
  std::vector<double> interleaved;
  for (int n = 0; n < 4410; ++n) {
    interleaved.push_back(0.5 * std::sin(0.1 * n));
    interleaved.push_back(0.5 * std::sin(0.1 * n + 1.0));
  }
  writeRaw(file, 2, 44100, interleaved);
  const StereoSignal resampled = readStereoWav(file, kSampleRate_Hz);
  EXPECT_EQ(resampled.left.size(), 4800u);
  EXPECT_EQ(resampled.sample_rate_Hz, kSampleRate_Hz);
  std::filesystem::remove(file);
}

TEST(SoundWavFile, BadRecordingsAreRefusedWithOneLine) {
  const std::filesystem::path file = temporaryFile("bad.wav");
  expectRefusal(temporaryFile("missing.wav"), "cannot read sound file");
  writeRaw(file, 1, 48000, std::vector<double>(480, 0.1));
  expectRefusal(file, "mono: expected 2 channels");
  writeRaw(file, 3, 48000, std::vector<double>(480 * 3, 0.1));
  expectRefusal(file, "expected 2 channels (left, right), got 3");
  writeRaw(file, 2, 48000, {});
  expectRefusal(file, "empty");
  writeRaw(file, 2, 48000, std::vector<double>(960, 0.0));
  expectRefusal(file, "silent");
  std::vector<double> clipped;
  for (int n = 0; n < 4800; ++n) {
    clipped.push_back(std::clamp(3.0 * std::sin(0.05 * n), -1.0, 1.0));  // a square-topped sine
    clipped.push_back(0.1 * std::sin(0.05 * n));
  }
  writeRaw(file, 2, 48000, clipped);
  expectRefusal(file, "clipped");
  writeRaw(file, 2, 4000, std::vector<double>(960, 0.1));
  expectRefusal(file, "sample rate 4000 Hz outside");
  std::filesystem::remove(file);
  EXPECT_THROW(writeStereoWav("/nonexistent-folder/x.wav", StereoSignal{{0.1}, {0.1}, kSampleRate_Hz}), SoundFileError);
}

// --- speech and the statistics over claps --------------------------------------------------------

TEST(SoundScene, SpeechFromEspeakIsPlacedAndLocalised) {
  const std::filesystem::path file = temporaryFile("speech.wav");
  const std::string command = "espeak-ng --stdout 'Doggy, turn around and look at me!' > '" + file.string() + "' 2>/dev/null";
  if (std::system(command.c_str()) != 0) GTEST_SKIP() << "espeak-ng is not installed";
  const std::vector<double> speech = readMonoWav(file, kSampleRate_Hz);
  std::filesystem::remove(file);
  EXPECT_GT(speech.size(), static_cast<std::size_t>(kSampleRate_Hz));  // over a second of speech
  const MicrophonePair pair = shippedPair();
  SceneSettings settings = sceneSettings();
  settings.duration_s = 1.0 + static_cast<double>(speech.size()) / kSampleRate_Hz;
  settings.snr_dB = 20.0;
  const double bearing_rad = radians(35.0);
  const Eigen::Vector3d source_in_base_m(3.0 * std::cos(bearing_rad), 3.0 * std::sin(bearing_rad), 1.6);
  const SceneSource sources[] = {{speech, baseToRoom_m(source_in_base_m, settings), 0.8}};
  const StereoSignal scene = renderScene(sources, pair, settings, 7);
  const std::vector<DirectionEstimate> estimates = localiseRecording(scene.left, scene.right, pair);
  ASSERT_FALSE(estimates.empty());
  // Speech is harder than claps (thesis §6.2: the robot turned mostly on hard vowels): the most
  // confident of its onsets, within 5°.
  const auto best = std::max_element(estimates.begin(), estimates.end(),
                                     [](const auto& a, const auto& b) { return a.confidence < b.confidence; });
  std::printf("speech: %zu onsets, the most confident at %.2f deg (truth 35)\n", estimates.size(),
              degrees(best->body_bearing_rad));
  EXPECT_NEAR(degrees(best->body_bearing_rad), 35.0, 5.0);
}

#endif  // DOGGY_SOUND_SLOW_TESTS

struct ClapStatistics {
  double median_error_deg = 0.0;
  double p90_error_deg = 0.0;
  double outlier_rate_10deg = 0.0;
  double detection_rate = 0.0;
};

/// Claps at random directions in front of the robot (±75° of the broadside, 1.5–3.5 m, hands
/// 1.0–1.6 m above the floor), a random yaw, in a 10 × 8 × 3 m room.
ClapStatistics clapStatistics(int trials, double snr_dB, double rt60_s, std::uint64_t seed) {
  const MicrophonePair pair = shippedPair();
  RandomStream random(seed);
  std::vector<double> errors_deg;
  int detected = 0;
  for (int trial = 0; trial < trials; ++trial) {
    SceneSettings settings = sceneSettings();
    settings.room.rt60_s = rt60_s;
    settings.snr_dB = snr_dB;
    settings.yaw_rad = random.uniform(-1.0, 1.0);
    const double relative_rad = random.uniform(radians(-75.0), radians(75.0));
    const double range_m = random.uniform(1.5, 3.5);
    const Eigen::Vector3d source_in_base_m(range_m * std::cos(settings.yaw_rad + relative_rad),
                                           range_m * std::sin(settings.yaw_rad + relative_rad), random.uniform(1.0, 1.6));
    const SceneSource sources[] = {{synthesiseSound(SoundKind::kClap, kSampleRate_Hz, seed * 1000 + static_cast<std::uint64_t>(trial)),
                                    baseToRoom_m(source_in_base_m, settings), 0.7}};
    const StereoSignal scene = renderScene(sources, pair, settings, seed * 7919 + static_cast<std::uint64_t>(trial));
    const std::vector<DirectionEstimate> estimates = localiseRecording(scene.left, scene.right, pair);
    if (estimates.empty()) continue;
    ++detected;
    // The truth: the bearing from the pair's centre in the yaw body frame.
    const Eigen::Vector3d centre_m = yawBodyToBase_m(0.5 * (pair.left_m + pair.right_m), settings.yaw_rad, settings.base_to_yaw_m);
    const double truth_rad = wrapAngle_rad(bearingInBase_rad(source_in_base_m - centre_m) - settings.yaw_rad);
    errors_deg.push_back(std::abs(degrees(wrapAngle_rad(estimates.front().body_bearing_rad - truth_rad))));
  }
  ClapStatistics statistics;
  statistics.detection_rate = static_cast<double>(detected) / trials;
  if (errors_deg.empty()) return statistics;
  std::sort(errors_deg.begin(), errors_deg.end());
  const auto quantile = [&errors_deg](double share) {
    return errors_deg[std::min(errors_deg.size() - 1, static_cast<std::size_t>(share * static_cast<double>(errors_deg.size())))];
  };
  statistics.median_error_deg = quantile(0.5);
  statistics.p90_error_deg = quantile(0.9);
  statistics.outlier_rate_10deg =
      static_cast<double>(std::count_if(errors_deg.begin(), errors_deg.end(), [](double e) { return e > 10.0; })) /
      static_cast<double>(errors_deg.size());
  return statistics;
}

void reportStatistics(const char* name, int trials, double snr_dB, double rt60_s, const ClapStatistics& s) {
  std::printf("%s: %d claps, SNR %.0f dB, RT60 %.2f s: median %.2f deg, p90 %.2f deg, >10 deg %.1f %%, detected %.1f %%\n",
              name, trials, snr_dB, rt60_s, s.median_error_deg, s.p90_error_deg, 100.0 * s.outlier_rate_10deg,
              100.0 * s.detection_rate);
}

#ifndef DOGGY_SOUND_SLOW_TESTS
TEST(SoundClapStatistics, MedianErrorAtSnr10dBAndRt60Of0p3s) {
  const int trials = 40;
  const ClapStatistics statistics = clapStatistics(trials, 10.0, 0.3, 1);
  reportStatistics("clap statistics", trials, 10.0, 0.3, statistics);
  EXPECT_GE(statistics.detection_rate, 0.95);
  EXPECT_LE(statistics.median_error_deg, 2.0);
}
#else
TEST(SoundClapStatisticsSlow, TargetsOfTheIssueOver300Scenes) {
  const int trials = 300;
  const ClapStatistics statistics = clapStatistics(trials, 10.0, 0.3, 2);
  reportStatistics("clap statistics", trials, 10.0, 0.3, statistics);
  EXPECT_GE(statistics.detection_rate, 0.98);
  EXPECT_LE(statistics.median_error_deg, 2.0);
  EXPECT_LE(statistics.p90_error_deg, 5.0);
  EXPECT_LE(statistics.outlier_rate_10deg, 0.02);
  for (const double snr_dB : {20.0, 5.0, 0.0}) {  // the curve down to 0 dB: reported, not a target
    reportStatistics("clap statistics", 100, snr_dB, 0.3, clapStatistics(100, snr_dB, 0.3, 3));
  }
}
#endif

}  // namespace
}  // namespace doggy::sound
