#include "doggy/fw/estimator.hpp"

#include "doggy/fw/gyro_model.hpp"

#if DOGGY_FW_CORTEX_M4_ASM
// cortex_m4/kalman_rank1_update.S: kalmanRank1UpdateReference below, one VLDM/VSTM per row.
extern "C" void doggy_fw_kalman_rank1_update(float* sigma, float* x, const float* sigma_h, float inverse,
                                             float innovation);
#endif

namespace doggy::fw {

namespace {
constexpr int kL = kBearingLinkCoordinates;
constexpr int kBearing = kL - kJoints;  // the two bearing coordinates come first in q_fb
// The shipped model's M_0⁻¹ couples each bearing coordinate with one joint only, b1 with q2 and
// b2 with q3 (the yaw bearing's tilt about the pitch and the roll axis), and q1 with nothing:
// q_fb = (b1, b2, q1, q2, q3), so row i's one off-diagonal entry is at kBearingPartner[i]
// (q1's "partner" is itself: none).
constexpr int kBearingPartner[kL] = {3, 4, 2, 0, 1};

}  // namespace

// out = A v, the transition of eq. (4.15)/(4.16), applied without forming A:
//   q̇ ← q̇ − T M_0⁻¹ (K (q − θ̄) + D (q̇ − θ̄̇));   q ← q + T (q̇ + q̇⁺)/2;   θ ← θ + T θ̇;   θ̇ ← θ̇,
// where θ̄ is θ on the joint coordinates and 0 on the bearing ones. The thesis' A = I + T_s A_c
// (explicit Euler) moves q with the old rate and lags half a sample; the trapezoid rule for the
// angle rows costs nothing more and removes that lag: on the bearing plant under a batting-like
// excitation the link-angle error falls from 9.6e-4 to 1.7e-4 rad RMS (test_firmware_model).
// kPairwise: T M_0⁻¹ is non-zero only on its diagonal and at kBearingPartner (configure), as the
// shipped model's M_0⁻¹: 9 of 25 entries. Then each row costs two multiply-adds instead of five,
// and with the partners known at compile time the coupling terms stay in registers (measured on
// the Cortex-M4: 25 instructions less per application of A than with the partners looked up).
// out[k · kStride] receives (A v)_k: a stride of kN writes A v as a column of a row-major matrix,
// which lets predict() transpose for free. v and out never overlap (__restrict, a GCC/Clang
// extension): without it every store would force the compiler to load v again.
template <int kStride, bool kPairwise>
void KalmanFilter::transition(const float* __restrict v, float* __restrict out) const {
  const float* const stiffness = config_.stiffness_Nm_per_rad;
  const float* const damping = config_.damping_Nms_per_rad;
  const float t_s = sample_time_s_;
  const float half_t_s = 0.5F * t_s;
  float coupling[kL];  // τ_cfb = K (q − θ̄) + D (q̇ − θ̄̇), eq. (3.18)
  for (int i = 0; i < kBearing; ++i) coupling[i] = stiffness[i] * v[kQ + i] + damping[i] * v[kQd + i];
  for (int i = kBearing; i < kL; ++i) {
    coupling[i] = stiffness[i] * (v[kQ + i] - v[kTheta + i - kBearing]) +
                  damping[i] * (v[kQd + i] - v[kThetad + i - kBearing]);
  }
#pragma GCC unroll 5
  for (int i = 0; i < kL; ++i) {
    float acceleration_step = 0.0F;
    if (kPairwise) {  // T M_0⁻¹ couples i with kBearingPartner[i] at most (configure)
      acceleration_step = t_minv_diagonal_[i] * coupling[i];
      if (kBearingPartner[i] != i) acceleration_step += t_minv_partner_[i] * coupling[kBearingPartner[i]];
    } else {
#pragma GCC unroll 5
      for (int j = 0; j < kL; ++j) acceleration_step += t_minv_[i][j] * coupling[j];
    }
    const float rate = v[kQd + i] - acceleration_step;
    out[(kQd + i) * kStride] = rate;
    out[(kQ + i) * kStride] = v[kQ + i] + half_t_s * (v[kQd + i] + rate);
  }
  for (int i = 0; i < kJoints; ++i) {
    out[(kTheta + i) * kStride] = v[kTheta + i] + t_s * v[kThetad + i];
    out[(kThetad + i) * kStride] = v[kThetad + i];
  }
}

void KalmanFilter::configure(const EstimatorConfig& config, float sample_time_s) {
  config_ = config;
  sample_time_s_ = sample_time_s;
  // Keep T_s M_0⁻¹, the only form the prediction needs, and see whether it has the shipped
  // model's pairs (non-zero only on the diagonal and at kBearingPartner): exact zeros contribute
  // nothing to a finite sum, so the pairwise form computes the same numbers with fewer operations.
  pairwise_ = true;
  for (int i = 0; i < kL; ++i) {
    t_minv_partner_[i] = 0.0F;
    for (int j = 0; j < kL; ++j) {
      const float value = config.link_inertia_inverse_per_kgm2[i][j] * sample_time_s;
      t_minv_[i][j] = value;
      if (j == i) {
        t_minv_diagonal_[i] = value;
      } else if (j == kBearingPartner[i]) {
        t_minv_partner_[i] = value;
      } else if (value != 0.0F) {
        pairwise_ = false;
      }
    }
  }
  initialised_ = false;
  predict_next_ = false;
}

void KalmanFilter::initialise(const float motor_angle_rad[kJoints]) {
  for (float& v : x_) v = 0.0F;
  for (int i = 0; i < kJoints; ++i) {
    x_[kTheta + i] = motor_angle_rad[i];
    x_[kQ + kBearing + i] = motor_angle_rad[i];
  }
  for (int i = 0; i < kN; ++i) {
    for (int j = 0; j < kN; ++j) p_[i][j] = 0.0F;
    p_[i][i] = config_.initial_std[i] * config_.initial_std[i];
  }
  initialised_ = true;
  predict_next_ = false;
}

void KalmanFilter::predict() {
  if (pairwise_) {
    predictWith<true>();
  } else {
    predictWith<false>();
  }
}

template <bool kPairwise>
void KalmanFilter::predictWith() {
  float next[kN];
  transition<1, kPairwise>(x_, next);  // eq. (4.8)
  for (int i = 0; i < kN; ++i) x_[i] = next[i];

  // Σ ← A Σ Aᵀ + Σ_x, eq. (4.9), as two passes of A over vectors, none of A formed.
  // The updates keep the upper triangle only: complete Σ's rows first.
  for (int i = 0; i < kN; ++i) {
    for (int j = i + 1; j < kN; ++j) p_[j][i] = p_[i][j];
  }
  // Pass 1: B = A Σ, column by column (Σ's column r is its row r), each written as a column.
  float b[kN][kN];
  for (int r = 0; r < kN; ++r) transition<kN, kPairwise>(p_[r], &b[0][r]);
  // Pass 2: Σ⁺ = A Bᵀ, column by column (Bᵀ's column c is B's row c): A Σ Aᵀ.
  for (int c = 0; c < kN; ++c) transition<kN, kPairwise>(b[c], &p_[0][c]);
  for (int i = 0; i < kN; ++i) p_[i][i] += config_.process_noise_std[i] * config_.process_noise_std[i];
}

template <int kFirst, int kCount>
void KalmanFilter::covarianceTimes(const float* h, float ph[kN]) const {
  // Unrolled for the measurement's columns (kFirst, kCount known at compile time): no index
  // arithmetic, Σ read from its upper triangle.
  for (int i = 0; i < kN; ++i) ph[i] = 0.0F;
#pragma GCC unroll 5
  for (int k = 0; k < kCount; ++k) {
    const int j = kFirst + k;
    const float hk = h[k];
#pragma GCC unroll 16
    for (int i = 0; i < j; ++i) ph[i] += p_[i][j] * hk;   // Σ_ij, i < j: column j of the upper triangle
#pragma GCC unroll 16
    for (int i = j; i < kN; ++i) ph[i] += p_[j][i] * hk;  // Σ_ij = Σ_ji, i ≥ j: row j
  }
}

template <int kFirst, int kCount>
bool KalmanFilter::updateScalar(const float* h, float z, float offset, float noise_variance) {
  float ph[kN];  // Σ hᵀ
  covarianceTimes<kFirst, kCount>(h, ph);
  float predicted = offset;
  float innovation_variance = noise_variance;
  for (int k = 0; k < kCount; ++k) {
    predicted += h[k] * x_[kFirst + k];
    innovation_variance += h[k] * ph[kFirst + k];
  }
  const float innovation = z - predicted;  // eq. (4.10)
  const float gate = config_.gate_sigma;
  if (!(innovation * innovation <= gate * gate * innovation_variance)) return false;
  const float inverse = 1.0F / innovation_variance;
  detail::kalmanRank1Update(p_, x_, ph, inverse, innovation);  // eq. (4.12)-(4.14)
  return true;
}

namespace detail {

void kalmanRank1UpdateReference(float sigma[kEstimatorStates][kEstimatorStates], float x[kEstimatorStates],
                                const float sigma_h[kEstimatorStates], float inverse, float innovation) {
  constexpr int kN = kEstimatorStates;
  // Unrolled completely (136 entries), so that no index arithmetic is left.
#pragma GCC unroll 16
  for (int i = 0; i < kN; ++i) {
    const float kalman_gain = sigma_h[i] * inverse;  // eq. (4.12)
    x[i] += kalman_gain * innovation;                // eq. (4.13)
#pragma GCC unroll 16
    for (int j = i; j < kN; ++j) sigma[i][j] -= kalman_gain * sigma_h[j];  // eq. (4.14), upper triangle
  }
}

void kalmanRank1Update(float sigma[kEstimatorStates][kEstimatorStates], float x[kEstimatorStates],
                       const float sigma_h[kEstimatorStates], float inverse, float innovation) {
#if DOGGY_FW_CORTEX_M4_ASM
  static_assert(kEstimatorStates == 16, "kalman_rank1_update.S is written for 16 states");
  doggy_fw_kalman_rank1_update(&sigma[0][0], x, sigma_h, inverse, innovation);
#else
  kalmanRank1UpdateReference(sigma, x, sigma_h, inverse, innovation);
#endif
}

}  // namespace detail

bool KalmanFilter::healthy() const {
  for (int i = 0; i < kN; ++i) {
    if (!isFinite(x_[i])) return false;
    const float variance = p_[i][i];
    if (!(variance > 0.0F && variance <= config_.max_variance)) return false;
  }
  return true;
}

KalmanFilter::StepReport KalmanFilter::step(const Measurement& z) {
  if (!initialised_) initialise(z.motor_angle_rad);
  if (predict_next_) predict();
  predict_next_ = true;
  return update(z);
}

KalmanFilter::StepReport KalmanFilter::update(const Measurement& z) {
  StepReport report;

  // H_n at the predicted state (eq. (4.17)): the gyro rows R_k G_k(q̂) on the q̇_fb block.
  const GyroMaps maps = gyroMaps(x_ + kQ);
  float body_rows[3][kL], head_rows[3][kL];
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < kL; ++j) {
      float body = 0.0F, head = 0.0F;
      for (int k = 0; k < 3; ++k) {
        body += config_.body_gyro_mounting[i][k] * maps.body[k][j];
        head += config_.head_gyro_mounting[i][k] * maps.head[k][j];
      }
      body_rows[i][j] = body;
      head_rows[i][j] = head;
    }
  }

  const float one = 1.0F;
  const float encoder_variance = config_.encoder_noise_std_rad * config_.encoder_noise_std_rad;
  // One instance per measured column: each update unrolled for its h (updateScalar).
  if (!updateScalar<kTheta, 1>(&one, z.motor_angle_rad[0], 0.0F, encoder_variance)) ++report.gated;
  if (!updateScalar<kTheta + 1, 1>(&one, z.motor_angle_rad[1], 0.0F, encoder_variance)) ++report.gated;
  if (!updateScalar<kTheta + 2, 1>(&one, z.motor_angle_rad[2], 0.0F, encoder_variance)) ++report.gated;
  const float body_variance = config_.body_gyro_noise_std_rad_per_s * config_.body_gyro_noise_std_rad_per_s;
  const float head_variance = config_.head_gyro_noise_std_rad_per_s * config_.head_gyro_noise_std_rad_per_s;
  // The yaw body's map G_1 has zero columns for the pitch and roll rates (gyroMaps: those joints
  // do not move the body the IMU I1 sits on), so the body gyro's rows act on q̇_b1, q̇_b2, q̇1 only.
  constexpr int kBodyRateColumns = kBearing + 1;
  for (int i = 0; i < 3; ++i) {
    if (!updateScalar<kQd, kBodyRateColumns>(body_rows[i], z.body_gyro_rad_per_s[i],
                                             config_.body_gyro_bias_rad_per_s[i], body_variance)) {
      ++report.gated;
    }
    if (!updateScalar<kQd, kL>(head_rows[i], z.head_gyro_rad_per_s[i], config_.head_gyro_bias_rad_per_s[i],
                               head_variance)) {
      ++report.gated;
    }
  }

  if (!healthy()) {
    report.diverged = true;
    initialise(z.motor_angle_rad);
  }
  return report;
}

void KalmanFilter::controlState(float x[kControlStates]) const {
  for (int i = 0; i < kJoints; ++i) {
    x[i] = x_[kQ + kBearing + i];
    x[kJoints + i] = x_[kQd + kBearing + i];
    x[2 * kJoints + i] = x_[kTheta + i];
    x[3 * kJoints + i] = x_[kThetad + i];
  }
}

}  // namespace doggy::fw
