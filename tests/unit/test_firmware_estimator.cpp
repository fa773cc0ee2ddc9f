// The firmware Kalman filter's prediction (thesis eq. (4.8)/(4.9), firmware/core/src/estimator.cpp)
// against a plain double-precision A Σ Aᵀ + Σ_x: the filter never forms A, keeps only Σ's upper
// triangle and has two code paths for T_s M_0⁻¹ — the pairwise one (at most one off-diagonal
// entry per row, as the shipped model's M_0⁻¹) and the dense one. Both are checked here, on the
// shipped configuration and on one with a dense M_0⁻¹. (The filter's accuracy on the plant is
// test_firmware_model's.)
#include <gtest/gtest.h>

#include <cmath>

#include "doggy/fw/estimator.hpp"
#include "doggy/solvers/firmware_export.hpp"
#include "support/test_parameters.hpp"

namespace {

namespace fw = doggy::fw;
constexpr int kN = fw::KalmanFilter::kN;
constexpr int kL = fw::kBearingLinkCoordinates;
constexpr int kBearing = kL - fw::kJoints;

// A v in double, written out from eq. (4.15)/(4.16) with the trapezoid angle rows.
void transition(const fw::EstimatorConfig& e, double t_s, const double v[kN], double out[kN]) {
  constexpr int q = fw::KalmanFilter::kQ, qd = fw::KalmanFilter::kQd, th = fw::KalmanFilter::kTheta,
                thd = fw::KalmanFilter::kThetad;
  double coupling[kL];
  for (int i = 0; i < kL; ++i) {
    const double motor = i >= kBearing ? v[th + i - kBearing] : 0.0;
    const double motor_rate = i >= kBearing ? v[thd + i - kBearing] : 0.0;
    coupling[i] = static_cast<double>(e.stiffness_Nm_per_rad[i]) * (v[q + i] - motor) +
                  static_cast<double>(e.damping_Nms_per_rad[i]) * (v[qd + i] - motor_rate);
  }
  for (int i = 0; i < kL; ++i) {
    double acceleration_step = 0.0;
    for (int j = 0; j < kL; ++j) acceleration_step += t_s * static_cast<double>(e.link_inertia_inverse_per_kgm2[i][j]) * coupling[j];
    out[qd + i] = v[qd + i] - acceleration_step;
    out[q + i] = v[q + i] + 0.5 * t_s * (v[qd + i] + out[qd + i]);
  }
  for (int i = 0; i < fw::kJoints; ++i) {
    out[th + i] = v[th + i] + t_s * v[thd + i];
    out[thd + i] = v[thd + i];
  }
}

// Steps the filter once (which fills Σ), predicts, and compares with A Σ Aᵀ + Σ_x in double.
void expectPredictionMatchesReference(const fw::FirmwareConfig& config) {
  fw::KalmanFilter kf;
  kf.configure(config.estimator, config.sample_time_s);
  fw::KalmanFilter::Measurement z{};
  for (int i = 0; i < fw::kJoints; ++i) {
    z.motor_angle_rad[i] = 0.1F * static_cast<float>(i + 1);
    z.body_gyro_rad_per_s[i] = 0.01F * static_cast<float>(i);
    z.head_gyro_rad_per_s[i] = -0.02F * static_cast<float>(i);
  }
  kf.step(z);  // initialise and update: Σ is dense now
  kf.predict();
  kf.update(z);  // and once more, so that Σ couples every block
  double p[kN][kN];
  double x[kN];
  for (int i = 0; i < kN; ++i) {
    x[i] = static_cast<double>(kf.state()[i]);
    for (int j = 0; j < kN; ++j) p[i][j] = static_cast<double>(kf.covariance(i, j));
  }
  kf.predict();

  const auto t_s = static_cast<double>(config.sample_time_s);
  double x_next[kN];
  transition(config.estimator, t_s, x, x_next);
  // A Σ column by column, then A (A Σ)ᵀ.
  double a_p[kN][kN];  // a_p[c] = A Σ[:, c]
  for (int c = 0; c < kN; ++c) {
    double column[kN];
    for (int r = 0; r < kN; ++r) column[r] = p[r][c];
    transition(config.estimator, t_s, column, a_p[c]);
  }
  double expected[kN][kN];
  for (int r = 0; r < kN; ++r) {
    double row[kN];  // (A Σ)[r, :]
    for (int c = 0; c < kN; ++c) row[c] = a_p[c][r];
    transition(config.estimator, t_s, row, expected[r]);
  }
  for (int i = 0; i < kN; ++i) {
    const auto noise = static_cast<double>(config.estimator.process_noise_std[i]);
    expected[i][i] += noise * noise;
  }

  double scale = 0.0;
  for (int i = 0; i < kN; ++i) scale = std::fmax(scale, std::fabs(expected[i][i]));
  for (int i = 0; i < kN; ++i) {
    EXPECT_NEAR(static_cast<double>(kf.state()[i]), x_next[i], 1e-6 * (1.0 + std::fabs(x_next[i]))) << "x " << i;
    for (int j = 0; j < kN; ++j) {
      EXPECT_NEAR(static_cast<double>(kf.covariance(i, j)), expected[i][j], 2e-6 * scale) << "Σ " << i << ", " << j;
      EXPECT_EQ(kf.covariance(i, j), kf.covariance(j, i));
    }
  }
}

TEST(FirmwareKalmanFilter, PredictsAsASigmaATransposedWithTheShippedPairwiseInertia) {
  const fw::FirmwareConfig config = doggy::solvers::firmwareConfig(doggy::test::shippedParameters());
  // The shipped M_0⁻¹ has at most one non-zero entry off the diagonal per row: the fast path.
  for (const auto& row : config.estimator.link_inertia_inverse_per_kgm2) {
    int off_diagonal = 0;
    for (int j = 0; j < kL; ++j) off_diagonal += row[j] != 0.0F ? 1 : 0;
    EXPECT_LE(off_diagonal, 2);
  }
  expectPredictionMatchesReference(config);
}

TEST(FirmwareKalmanFilter, PredictsAsASigmaATransposedWithADenseInertia) {
  fw::FirmwareConfig config = doggy::solvers::firmwareConfig(doggy::test::shippedParameters());
  auto& m = config.estimator.link_inertia_inverse_per_kgm2;
  for (int i = 0; i < kL; ++i) {
    for (int j = 0; j < kL; ++j) {
      if (i != j && m[i][j] == 0.0F) m[i][j] = 0.1F * static_cast<float>(1 + i + j);  // symmetric, dense
    }
  }
  expectPredictionMatchesReference(config);
}

}  // namespace
