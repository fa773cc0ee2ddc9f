#pragma once
// The microcontroller's Kalman filter, thesis §4.4: the flexible-bearing model (16 states) with
// the thesis' simplifications (the input as process noise, constant link inertia M_0 = M_fb(0),
// no motor-side coupling or friction), so that the transition is the constant
//   A = I + T_s A_c                                           eq. (4.15), (4.16)
// (with one improvement: the angles integrate the rates by the trapezoid rule, which removes the
// half-sample lag of explicit Euler; estimator.cpp says what it gains) and the measurements Z = (θ, ω_1, ω_2) of the encoders and the two gyroscopes are linear in
// the state with H_n taken at the predicted state (eq. (4.17)).
//
// Prediction (4.8)/(4.9) exploits A's structure: A_c has identity blocks and one dense 5 × 16
// row block M_0⁻¹ [K, D, −K̄, −D̄], so A P Aᵀ costs about 1 500 multiply-adds instead of 8 200.
// The update (4.10)–(4.14) processes the nine measurement components one at a time, which is
// exact for the diagonal Σ_meas (each gyro's noise is independent per axis) and needs no matrix
// inverse; each component passes an innovation gate |y| ≤ gate √s first.
// A finite/positive-definiteness guard checks the result; a filter that fails it re-initialises
// from the encoders and says so.

#include <cstdint>

#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/messages.hpp"

namespace doggy::fw {

class KalmanFilter {
 public:
  static constexpr int kN = kEstimatorStates;
  // Offsets of the state blocks (x_fb = (q_fb, q̇_fb, θ, θ̇)).
  static constexpr int kQ = 0;
  static constexpr int kQd = kBearingLinkCoordinates;
  static constexpr int kTheta = 2 * kBearingLinkCoordinates;
  static constexpr int kThetad = kTheta + kJoints;

  struct Measurement {
    float motor_angle_rad[kJoints];    ///< from the encoder counts
    float body_gyro_rad_per_s[3];      ///< ^{I1}ω_1
    float head_gyro_rad_per_s[3];      ///< ^{I2}ω_2
  };

  struct StepReport {
    std::uint32_t gated = 0;  ///< measurement components the gate rejected
    bool diverged = false;    ///< the guard failed: the filter re-initialised from the encoders
  };

  void configure(const EstimatorConfig& config, float sample_time_s);

  /// Starts from the encoders: θ measured, the links aligned with the motors (q = θ̄), at rest.
  void initialise(const float motor_angle_rad[kJoints]);

  /// One sample: predict from the previous estimate (skipped on the first sample after
  /// initialise) and update with this sample's measurement.
  StepReport step(const Measurement& z);

  bool initialised() const { return initialised_; }
  const float* state() const { return x_; }
  float variance(int i) const { return p_[i][i]; }
  /// The controller's rigid view x = (q, q̇, θ, θ̇) (the bearing coordinates dropped).
  void controlState(float x[kControlStates]) const;

 private:
  void predict();
  // One scalar measurement z = h x + offset with h nonzero on `count` entries from `first`.
  bool updateScalar(const float* h, int first, int count, float z, float offset, float noise_variance);
  bool healthy() const;

  EstimatorConfig config_{};
  float sample_time_s_ = 0.0F;
  float x_[kN] = {};
  float p_[kN][kN] = {};
  bool initialised_ = false;
  bool predict_next_ = false;
};

}  // namespace doggy::fw
