#include "doggy/fw/estimator.hpp"

#include "doggy/fw/gyro_model.hpp"

namespace doggy::fw {

namespace {
constexpr int kN = KalmanFilter::kN;
constexpr int kL = kBearingLinkCoordinates;
constexpr int kBearing = kL - kJoints;  // the two bearing coordinates come first in q_fb

bool finite(float value) { return value == value && value <= 3.4e38F && value >= -3.4e38F; }

// out = A v, the transition of eq. (4.15)/(4.16), applied without forming A:
//   q̇ ← q̇ − T M_0⁻¹ (K (q − θ̄) + D (q̇ − θ̄̇));   q ← q + T (q̇ + q̇⁺)/2;   θ ← θ + T θ̇;   θ̇ ← θ̇,
// where θ̄ is θ on the joint coordinates and 0 on the bearing ones. The thesis' A = I + T_s A_c
// (explicit Euler) moves q with the old rate and lags half a sample; the trapezoid rule for the
// angle rows costs nothing more and removes that lag: on the bearing plant under a batting-like
// excitation the link-angle error falls from 9.6e-4 to 1.7e-4 rad RMS (test_firmware_model).
void applyTransition(const float v[kN], float out[kN], const float t_minv[kL][kL],
                     const float stiffness[kL], const float damping[kL], float t_s) {
  constexpr int q = KalmanFilter::kQ, qd = KalmanFilter::kQd, th = KalmanFilter::kTheta,
                thd = KalmanFilter::kThetad;
  float coupling[kL];  // τ_cfb = K (q − θ̄) + D (q̇ − θ̄̇), eq. (3.18)
  for (int i = 0; i < kL; ++i) {
    const float motor = i >= kBearing ? v[th + i - kBearing] : 0.0F;
    const float motor_rate = i >= kBearing ? v[thd + i - kBearing] : 0.0F;
    coupling[i] = stiffness[i] * (v[q + i] - motor) + damping[i] * (v[qd + i] - motor_rate);
  }
  for (int i = 0; i < kL; ++i) {
    float acceleration_step = 0.0F;
    for (int j = 0; j < kL; ++j) acceleration_step += t_minv[i][j] * coupling[j];
    out[qd + i] = v[qd + i] - acceleration_step;
    out[q + i] = v[q + i] + 0.5F * t_s * (v[qd + i] + out[qd + i]);
  }
  for (int i = 0; i < kJoints; ++i) {
    out[th + i] = v[th + i] + t_s * v[thd + i];
    out[thd + i] = v[thd + i];
  }
}
}  // namespace

void KalmanFilter::configure(const EstimatorConfig& config, float sample_time_s) {
  config_ = config;
  sample_time_s_ = sample_time_s;
  // Keep T_s M_0⁻¹ in the config copy: the prediction needs only that product.
  for (auto& row : config_.link_inertia_inverse_per_kgm2) {
    for (float& v : row) v *= sample_time_s;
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
  const auto& t_minv = config_.link_inertia_inverse_per_kgm2;  // T_s M_0⁻¹ (configure)
  float next[kN];
  applyTransition(x_, next, t_minv, config_.stiffness_Nm_per_rad, config_.damping_Nms_per_rad, sample_time_s_);
  for (int i = 0; i < kN; ++i) x_[i] = next[i];

  // Σ ← A Σ Aᵀ + Σ_x, eq. (4.9): B = A Σ column by column (Σ's columns are its rows), then
  // A Bᵀ column by column, which is A Σ Aᵀ since Σ is symmetric.
  float b[kN][kN];  // b[c] = A Σ[:, c], i.e. B's column c
  for (int c = 0; c < kN; ++c) {
    applyTransition(p_[c], b[c], t_minv, config_.stiffness_Nm_per_rad, config_.damping_Nms_per_rad, sample_time_s_);
  }
  float row_of_b[kN];
  for (int r = 0; r < kN; ++r) {
    for (int c = 0; c < kN; ++c) row_of_b[c] = b[c][r];
    applyTransition(row_of_b, p_[r], t_minv, config_.stiffness_Nm_per_rad, config_.damping_Nms_per_rad, sample_time_s_);
  }
  // Symmetric up to rounding: keep the upper triangle, add Σ_x.
  for (int i = 0; i < kN; ++i) {
    for (int j = i + 1; j < kN; ++j) p_[j][i] = p_[i][j];
    p_[i][i] += config_.process_noise_std[i] * config_.process_noise_std[i];
  }
}

bool KalmanFilter::updateScalar(const float* h, int first, int count, float z, float offset,
                                float noise_variance) {
  float ph[kN];  // Σ hᵀ
  for (int i = 0; i < kN; ++i) {
    float sum = 0.0F;
    for (int k = 0; k < count; ++k) sum += p_[i][first + k] * h[k];
    ph[i] = sum;
  }
  float predicted = offset;
  float innovation_variance = noise_variance;
  for (int k = 0; k < count; ++k) {
    predicted += h[k] * x_[first + k];
    innovation_variance += h[k] * ph[first + k];
  }
  const float innovation = z - predicted;  // eq. (4.10)
  const float gate = config_.gate_sigma;
  if (!(innovation * innovation <= gate * gate * innovation_variance)) return false;
  const float inverse = 1.0F / innovation_variance;
  for (int i = 0; i < kN; ++i) {
    const float kalman_gain = ph[i] * inverse;  // eq. (4.12)
    x_[i] += kalman_gain * innovation;          // eq. (4.13)
    for (int j = i; j < kN; ++j) p_[i][j] -= kalman_gain * ph[j];  // eq. (4.14)
  }
  for (int i = 0; i < kN; ++i) {
    for (int j = i + 1; j < kN; ++j) p_[j][i] = p_[i][j];
  }
  return true;
}

bool KalmanFilter::healthy() const {
  for (int i = 0; i < kN; ++i) {
    if (!finite(x_[i])) return false;
    const float variance = p_[i][i];
    if (!(variance > 0.0F && variance <= config_.max_variance)) return false;
  }
  return true;
}

KalmanFilter::StepReport KalmanFilter::step(const Measurement& z) {
  StepReport report;
  if (!initialised_) initialise(z.motor_angle_rad);
  if (predict_next_) predict();
  predict_next_ = true;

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
  for (int i = 0; i < kJoints; ++i) {
    if (!updateScalar(&one, kTheta + i, 1, z.motor_angle_rad[i], 0.0F, encoder_variance)) ++report.gated;
  }
  const float body_variance = config_.body_gyro_noise_std_rad_per_s * config_.body_gyro_noise_std_rad_per_s;
  const float head_variance = config_.head_gyro_noise_std_rad_per_s * config_.head_gyro_noise_std_rad_per_s;
  for (int i = 0; i < 3; ++i) {
    if (!updateScalar(body_rows[i], kQd, kL, z.body_gyro_rad_per_s[i], config_.body_gyro_bias_rad_per_s[i],
                      body_variance)) {
      ++report.gated;
    }
    if (!updateScalar(head_rows[i], kQd, kL, z.head_gyro_rad_per_s[i], config_.head_gyro_bias_rad_per_s[i],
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
