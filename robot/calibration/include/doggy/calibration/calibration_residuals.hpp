#pragma once
// The error functions F of thesis eq. (4.1) as Ceres cost functions, each whitened (divided by
// its standard deviation, so the sum of squares is ½‖F‖²_Σ), with analytic Jacobians:
//
// - DynamicsResidual: x_{n+1} − F(x_n, p_n; ϑ), the state transition with the logged pwm
//   (thesis §4.2, Fig. 4.1), whitened by the process standard deviations (diagonal Σ);
// - EncoderResidual: θ_n − count_n · resolution, whitened by the quantisation standard deviation
//   resolution/√12 (a mid-tread quantiser's error is uniform over one count);
// - GyroResidual: ^{I}ω̂_n − ^{I}ω_n, eq. (4.4)/(4.7) with the prediction of eq. (4.5)/(4.6),
//   whitened by the gyro's white-noise standard deviation.
//
// And MountingRotationManifold, the SO(3) manifold of a mounting rotation stored as a unit
// quaternion. These are exposed for the tests (every Jacobian against finite differences).

#include <memory>
#include <mutex>

#include <ceres/cost_function.h>
#include <ceres/manifold.h>
#include <ceres/sized_cost_function.h>

#include "doggy/calibration/calibration_model.hpp"

namespace doggy::calibration {

/// The dynamics model at the parameter value Ceres is evaluating. Building a CalibrationDynamics
/// builds the link inertia, far too slow per residual; but every residual of one evaluation
/// sees the same λ, so the model is rebuilt once per new λ and shared (thread-safe: Ceres
/// evaluates residual blocks on several threads).
template <int NL>
class DynamicsModelCache {
 public:
  using Dynamics = CalibrationDynamics<NL>;
  DynamicsModelCache(robot::RobotParameters base, int substeps, bool coriolis);
  /// The model at λ = log_parameters[0 .. kParameters). Throws std::invalid_argument for a
  /// non-finite λ (the residual turns that into a failed evaluation).
  std::shared_ptr<const Dynamics> at(const double* log_parameters) const;

 private:
  robot::RobotParameters base_;
  int substeps_;
  bool coriolis_;
  mutable std::mutex mutex_;
  mutable std::shared_ptr<const Dynamics> current_;
};

extern template class DynamicsModelCache<3>;
extern template class DynamicsModelCache<5>;

/// Parameter blocks: x_n (kStates), x_{n+1} (kStates), λ = ln ϑ_dyn (kParameters).
template <int NL>
class DynamicsResidual final
    : public ceres::SizedCostFunction<CalibrationDynamics<NL>::kStates, CalibrationDynamics<NL>::kStates,
                                      CalibrationDynamics<NL>::kStates, CalibrationDynamics<NL>::kParameters> {
 public:
  using Dynamics = CalibrationDynamics<NL>;
  using State = typename Dynamics::State;
  /// `inverse_process_std` holds 1/σ per state entry (rad⁻¹ or s/rad). It is shared by every
  /// residual and read at each evaluation, so the caller can change Σ between solves (the
  /// continuation of calibration.cpp); it and `cache` must outlive the residual.
  DynamicsResidual(const DynamicsModelCache<NL>& cache, const Eigen::Vector3d& pwm, const State& inverse_process_std)
      : cache_(&cache), pwm_(pwm), inverse_std_(&inverse_process_std) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  const DynamicsModelCache<NL>* cache_;
  Eigen::Vector3d pwm_;
  const State* inverse_std_;
};

/// Parameter block: x_n.
template <int NL>
class EncoderResidual final : public ceres::SizedCostFunction<3, robot::FlexibleJointModel<NL>::kStates> {
 public:
  EncoderResidual(const Eigen::Vector3d& measured_angle_rad, double quantisation_std_rad)
      : measured_rad_(measured_angle_rad), inverse_std_(1.0 / quantisation_std_rad) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  Eigen::Vector3d measured_rad_;
  double inverse_std_;
};

/// Parameter blocks: x_n, the gyro's bias ω_0 (3, rad/s), its mounting rotation (4, unit
/// quaternion w, x, y, z on MountingRotationManifold).
template <int NL>
class GyroResidual final : public ceres::SizedCostFunction<3, robot::FlexibleJointModel<NL>::kStates, 3, 4> {
 public:
  GyroResidual(const robot::SerialChain<NL>& chain, Gyro gyro, const Eigen::Vector3d& measured_rad_per_s,
               double noise_std_rad_per_s)
      : chain_(&chain), gyro_(gyro), measured_(measured_rad_per_s), inverse_std_(1.0 / noise_std_rad_per_s) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  const robot::SerialChain<NL>* chain_;
  Gyro gyro_;
  Eigen::Vector3d measured_;
  double inverse_std_;
};

extern template class DynamicsResidual<3>;
extern template class DynamicsResidual<5>;
extern template class EncoderResidual<3>;
extern template class EncoderResidual<5>;
extern template class GyroResidual<3>;
extern template class GyroResidual<5>;

/// A mounting rotation R on SO(3), stored as a unit quaternion (w, x, y, z) and perturbed on
/// the right, R ⊞ δ = R Exp(δ): δ (rad) is a rotation in the coordinates of the frame the IMU is
/// mounted on (J1' or EOF). With `rotate_about_frame_z` false the tangent space is (δx, δy)
/// only: in the rigid model the yaw body turns about its z axis alone, so the body IMU sees
/// R e_z q̇1 and a mounting rotation about that axis is invisible to every measurement — it is
/// held at its initial value instead of making the problem rank-deficient.
class MountingRotationManifold final : public ceres::Manifold {
 public:
  explicit MountingRotationManifold(bool rotate_about_frame_z) : free_z_(rotate_about_frame_z) {}
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return free_z_ ? 3 : 2; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;

 private:
  bool free_z_;
};

}  // namespace doggy::calibration
