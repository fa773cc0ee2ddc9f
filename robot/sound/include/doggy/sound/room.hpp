#pragma once
// A shoebox room's impulse response by the image-source model (Allen & Berkley 1979): every
// reflection path is a straight line from a mirror image of the source, attenuated by 1/(4πr)
// and by the walls' reflection coefficient once per wall hit, and placed at its delay r/c as a
// fractional delay (a Hann-windowed sinc). The walls' absorption follows from a requested RT60:
// by Eyring's or Sabine's formula, or (the default) by the image-source model's own decay. The
// diffuse-field formulas assume every path hits a wall once per mean free path 4V/S; in a box
// the images in directions of few wall hits decay slower and dominate the late energy, so
// Eyring's absorption gives a measured RT60 about 1.3 times the requested one. The model's
// own decay averages the wall hits over the directions instead (Lehmann & Johansson 2008).
// Schroeder's backward integration measures the decay back.

#include <cstddef>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace doggy::sound {

/// An empty box [0, x] × [0, y] × [0, z] with one absorption coefficient on all six walls.
struct ShoeboxRoom {
  Eigen::Vector3d size_m = Eigen::Vector3d(8.0, 6.0, 3.0);
  double rt60_s = 0.3;
};

/// Sabine: RT60 = 0.161 V / (S α) → α = 0.161 V / (S RT60). Throws std::invalid_argument when
/// the room cannot be that dry (α > 1).
double sabineAbsorption(const ShoeboxRoom& room);
/// Eyring: RT60 = 0.161 V / (−S ln(1 − α)) → α = 1 − exp(−0.161 V / (S RT60)).
double eyringAbsorption(const ShoeboxRoom& room);
/// The pressure reflection coefficient of a wall absorbing the energy share α: β = sqrt(1 − α).
double reflectionCoefficient(double absorption);

/// The reflection coefficient β with which the image-source model itself decays by 60 dB in
/// RT60. An image at distance r in direction u has hit the walls n(u) = r Σ_i |u_i| / L_i times,
/// so the energy arriving at t = r/c is E(t) ∝ ∫ β^{2 n(u)} dΩ (the image density grows with r²
/// as the 1/r² spreading falls). With β = e^{−a} the decay's time scales with 1/a: the T20 of
/// Schroeder's integral of E for a = 1, divided by the requested RT60, is a.
double imageSourceReflectionCoefficient(const ShoeboxRoom& room, double speed_of_sound_mps);

enum class AbsorptionRule { kImageSourceDecay, kEyring, kSabine };

struct ImageSourceSettings {
  double length_s = 0.0;      ///< of the response; 0: the room's RT60 (the decay to −60 dB)
  int max_order = -1;         ///< most wall hits per path; −1: all within length_s
  int kernel_half_width = 16;  ///< taps each side of a fractional delay
  AbsorptionRule absorption = AbsorptionRule::kImageSourceDecay;
  /// A second-order Butterworth high-pass on the response (0: none), as Allen & Berkley's: with
  /// positive reflection coefficients the dense late images add up coherently at the lowest
  /// frequencies, a tail decaying half as fast in dB that no room has.
  double high_pass_Hz = 80.0;
  double speed_of_sound_mps = 343.2;
  double sample_rate_Hz = 48000.0;
};

/// The response from `source_m` to `receiver_m` (room coordinates, both inside the room), the
/// walls' β by settings.absorption. Sample n is time n / sample_rate_Hz after the emission.
std::vector<double> roomImpulseResponse(const ShoeboxRoom& room, const Eigen::Vector3d& source_m,
                                        const Eigen::Vector3d& receiver_m, const ImageSourceSettings& settings);

/// Adds gain · h(n − delay) to `signal` for a delay in samples, h the Hann-windowed sinc of
/// `half_width` taps each side (taps outside the signal are dropped).
void addFractionalImpulse(std::vector<double>& signal, double delay_samples, double gain, int half_width);

/// The reverberation time from Schroeder's backward integral E(t) = ∫_t^∞ h²: the least-squares
/// line through its level between −5 dB and −(5 + fit_range_dB) dB, extrapolated to −60 dB
/// (T20 for fit_range_dB = 20). The integral starts at `start_sample` (the direct sound).
double schroederReverberationTime_s(std::span<const double> impulse_response, double sample_rate_Hz,
                                    std::size_t start_sample, double fit_range_dB = 20.0);

}  // namespace doggy::sound
