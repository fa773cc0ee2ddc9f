#pragma once
// The microcontroller's Kalman filter, thesis §4.4: the flexible-bearing model (16 states) with
// the thesis' simplifications (the input as process noise, constant link inertia M_0 = M_fb(0),
// no motor-side coupling or friction), so that the transition is the constant
//   A = I + T_s A_c                                           eq. (4.15), (4.16)
// (with one improvement: the angles integrate the rates by the trapezoid rule, which removes the
// half-sample lag of explicit Euler; estimator.cpp says what it gains) and the measurements Z = (θ, ω_1, ω_2) of the encoders and the two gyroscopes are linear in
// the state with H_n taken at the predicted state (eq. (4.17)).
//
// Prediction (4.8)/(4.9) exploits A's structure: A_c has identity blocks and one 5 × 16 row
// block M_0⁻¹ [K, D, −K̄, −D̄] with K, D diagonal, and M_0⁻¹ itself is sparse (the shipped model:
// 9 of 25 entries, each bearing coordinate coupled to one joint), which configure() detects, so
// A P Aᵀ is 32 applications of A to a vector, about 1 400 floating-point operations in all
// (1 900 for a dense M_0⁻¹), instead of the 8 200 multiply-adds of a dense A.
// The update (4.10)–(4.14) processes the nine measurement components one at a time, which is
// exact for the diagonal Σ_meas (each gyro's noise is independent per axis) and needs no matrix
// inverse; each component passes an innovation gate |y| ≤ gate √s first.
// Σ is symmetric, and only its upper triangle (j ≥ i) is kept up to date: the updates touch 136
// entries each instead of 256, and Σ is mirrored once per sample (at the start of the
// prediction) instead of after each of the nine updates.
// A finite/positive-definiteness guard checks the result; a filter that fails it re-initialises
// from the encoders and says so.

#include <cstdint>

#include "doggy/fw/firmware_config.hpp"
#include "doggy/fw/messages.hpp"

namespace doggy::fw {

namespace detail {
/// The scalar measurement update's covariance and state step, eq. (4.12)-(4.14): with
/// K_i = (Σhᵀ)_i · inverse, x_i += K_i · innovation and Σ_ij −= K_i (Σhᵀ)_j on the upper triangle
/// (j ≥ i). `sigma_h` must not alias `sigma` or `x`.
/// kalmanRank1Update is what the filter calls: on the Cortex-M4F the assembly of
/// core/src/cortex_m4/kalman_rank1_update.S, elsewhere the C++ reference. The two round alike
/// (the same operations in the same order, multiply-adds fused as GCC contracts them on the M4);
/// the benchmark image checks them against each other bit for bit (test_m4_bench).
void kalmanRank1Update(float sigma[kEstimatorStates][kEstimatorStates], float x[kEstimatorStates],
                       const float sigma_h[kEstimatorStates], float inverse, float innovation);
void kalmanRank1UpdateReference(float sigma[kEstimatorStates][kEstimatorStates], float x[kEstimatorStates],
                                const float sigma_h[kEstimatorStates], float inverse, float innovation);
}  // namespace detail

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

  // The two halves of step(), public for the Cortex-M4 benchmark (firmware/app/bench.cpp), which
  // times them apart: step() = [initialise on the first sample] + predict() + update(z).
  /// The time update, eq. (4.8)/(4.9).
  void predict();
  /// The measurement update, eq. (4.10)–(4.14), with the divergence guard.
  StepReport update(const Measurement& z);

  bool initialised() const { return initialised_; }
  const float* state() const { return x_; }
  float variance(int i) const { return p_[i][i]; }
  /// Σ_ij (either triangle).
  float covariance(int i, int j) const { return i <= j ? p_[i][j] : p_[j][i]; }
  /// The controller's rigid view x = (q, q̇, θ, θ̇) (the bearing coordinates dropped).
  void controlState(float x[kControlStates]) const;

 private:
  // out = A v (eq. (4.15)/(4.16) with the trapezoid angle rows), (A v)_k at out[k · kStride].
  template <int kStride, bool kPairwise>
  void transition(const float* __restrict v, float* __restrict out) const;
  template <bool kPairwise>
  void predictWith();
  // One scalar measurement z = h x + offset with h nonzero on kCount entries from kFirst.
  template <int kFirst, int kCount>
  bool updateScalar(const float* h, float z, float offset, float noise_variance);
  // Σ hᵀ for that h, from the upper triangle.
  template <int kFirst, int kCount>
  void covarianceTimes(const float* h, float ph[kN]) const;
  bool healthy() const;

  EstimatorConfig config_{};
  float sample_time_s_ = 0.0F;
  float t_minv_[kBearingLinkCoordinates][kBearingLinkCoordinates] = {};  ///< T_s M_0⁻¹ (configure)
  // The same when pairwise_ (T_s M_0⁻¹ non-zero only on its diagonal and on the bearing pairs of
  // kBearingPartner, estimator.cpp): row i has t_minv_diagonal_[i] at i and t_minv_partner_[i]
  // at kBearingPartner[i], nothing else.
  bool pairwise_ = false;
  float t_minv_diagonal_[kBearingLinkCoordinates] = {};
  float t_minv_partner_[kBearingLinkCoordinates] = {};
  float x_[kN] = {};
  float p_[kN][kN] = {};  ///< Σ; only the upper triangle j ≥ i is current
  bool initialised_ = false;
  bool predict_next_ = false;
};

}  // namespace doggy::fw
