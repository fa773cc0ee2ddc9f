#include "doggy/calibration/calibration_residuals.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace doggy::calibration {

template <int NL>
DynamicsModelCache<NL>::DynamicsModelCache(robot::RobotParameters base, int substeps, bool coriolis)
    : base_(std::move(base)), substeps_(substeps), coriolis_(coriolis) {}

template <int NL>
std::shared_ptr<const typename DynamicsModelCache<NL>::Dynamics> DynamicsModelCache<NL>::at(
    const double* log_parameters) const {
  const Eigen::Map<const typename Dynamics::LogParameters> lambda(log_parameters);
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    if (current_ && current_->logParameters() == lambda) return current_;
  }
  // Built outside the lock: a second thread arriving at the same new λ builds its own copy,
  // which costs one model construction and keeps the lock short.
  auto fresh = std::make_shared<const Dynamics>(base_, lambda, substeps_, coriolis_);
  const std::lock_guard<std::mutex> lock(mutex_);
  current_ = fresh;
  return fresh;
}

template <int NL>
bool DynamicsResidual<NL>::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  constexpr int kStates = Dynamics::kStates;
  constexpr int kParameters = Dynamics::kParameters;
  const Eigen::Map<const State> x(parameters[0]);
  const Eigen::Map<const State> x_next(parameters[1]);
  std::shared_ptr<const Dynamics> dynamics;
  try {
    dynamics = cache_->at(parameters[2]);
  } catch (const std::invalid_argument&) {
    return false;  // a non-finite trial λ: Ceres rejects the step
  }
  Eigen::Map<State> r(residuals);
  const State& inverse_std = *inverse_std_;
  const bool want_jacobians = jacobians != nullptr && (jacobians[0] != nullptr || jacobians[1] != nullptr || jacobians[2] != nullptr);
  if (!want_jacobians) {
    r = inverse_std.cwiseProduct(x_next - dynamics->step(x, pwm_));
    return r.allFinite();
  }
  typename Dynamics::StateMatrix a;
  typename Dynamics::ParameterJacobian j;
  r = inverse_std.cwiseProduct(x_next - dynamics->stepWithJacobians(x, pwm_, a, j));
  using RowMajorStates = Eigen::Matrix<double, kStates, kStates, Eigen::RowMajor>;
  using RowMajorParameters = Eigen::Matrix<double, kStates, kParameters, Eigen::RowMajor>;
  if (jacobians[0] != nullptr) Eigen::Map<RowMajorStates>{jacobians[0]} = -(inverse_std.asDiagonal() * a);
  if (jacobians[1] != nullptr) Eigen::Map<RowMajorStates>{jacobians[1]} = RowMajorStates(inverse_std.asDiagonal());
  if (jacobians[2] != nullptr) Eigen::Map<RowMajorParameters>{jacobians[2]} = -(inverse_std.asDiagonal() * j);
  return r.allFinite() && a.allFinite() && j.allFinite();
}

template <int NL>
bool EncoderResidual<NL>::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  using Model = robot::FlexibleJointModel<NL>;
  const Eigen::Map<const typename Model::State> x(parameters[0]);
  Eigen::Map<Eigen::Vector3d>{residuals} = inverse_std_ * (x.template segment<3>(Model::kTheta) - measured_rad_);
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, Model::kStates, Eigen::RowMajor>> jac(jacobians[0]);
    jac.setZero();
    jac.template middleCols<3>(Model::kTheta) = inverse_std_ * Eigen::Matrix3d::Identity();
  }
  return true;
}

template <int NL>
bool GyroResidual<NL>::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  using Model = robot::FlexibleJointModel<NL>;
  const Eigen::Map<const typename Model::State> x(parameters[0]);
  const Eigen::Map<const Eigen::Vector3d> bias(parameters[1]);
  const Eigen::Map<const Eigen::Vector4d> rotation(parameters[2]);
  const bool want_state = jacobians != nullptr && jacobians[0] != nullptr;
  const bool want_rotation = jacobians != nullptr && jacobians[2] != nullptr;
  Eigen::Matrix<double, 3, Model::kStates> d_state;
  Eigen::Matrix<double, 3, 4> d_rotation;
  const Eigen::Vector3d predicted = predictGyro<NL>(*chain_, gyro_, x, rotation, bias, want_state ? &d_state : nullptr,
                                                    want_rotation ? &d_rotation : nullptr);
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = inverse_std_ * (predicted - measured_);  // eq. (4.4)/(4.7)
  if (want_state) Eigen::Map<Eigen::Matrix<double, 3, Model::kStates, Eigen::RowMajor>>{jacobians[0]} = inverse_std_ * d_state;
  if (jacobians != nullptr && jacobians[1] != nullptr) {
    Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>{jacobians[1]} = inverse_std_ * Eigen::Matrix3d::Identity();
  }
  if (want_rotation) Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>{jacobians[2]} = inverse_std_ * d_rotation;
  return r.allFinite();
}

template class DynamicsModelCache<3>;
template class DynamicsModelCache<5>;
template class DynamicsResidual<3>;
template class DynamicsResidual<5>;
template class EncoderResidual<3>;
template class EncoderResidual<5>;
template class GyroResidual<3>;
template class GyroResidual<5>;

// --- MountingRotationManifold -----------------------------------------------------------------

namespace {
/// L(a) with a ⊗ b = L(a) b for quaternions (w, x, y, z).
Eigen::Matrix4d leftProductMatrix(const double* a) {
  const double w = a[0], x = a[1], y = a[2], z = a[3];
  Eigen::Matrix4d l;
  l << w, -x, -y, -z,
       x, w, -z, y,
       y, z, w, -x,
       z, -y, x, w;
  return l;
}
}  // namespace

bool MountingRotationManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Eigen::Vector3d rotation(delta[0], delta[1], free_z_ ? delta[2] : 0.0);
  Eigen::Vector4d result = leftProductMatrix(x) * quaternionFromRotationVector(rotation);
  result.normalize();  // keeps rounding from walking the quaternion off the sphere
  Eigen::Map<Eigen::Vector4d>{x_plus_delta} = result;
  return result.allFinite();
}

bool MountingRotationManifold::PlusJacobian(const double* x, double* jacobian) const {
  // d/dδ (x ⊗ (1, δ/2)) at δ = 0 = ½ L(x) [0; I].
  const Eigen::Matrix<double, 4, 3> full = 0.5 * leftProductMatrix(x).rightCols<3>();
  if (free_z_) {
    Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>>{jacobian} = full;
  } else {
    Eigen::Map<Eigen::Matrix<double, 4, 2, Eigen::RowMajor>>{jacobian} = full.leftCols<2>();
  }
  return true;
}

bool MountingRotationManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  // δ = Log(x⁻¹ ⊗ y); for a unit quaternion x⁻¹ is its conjugate, and L(x)ᵀ = L(x⁻¹).
  const Eigen::Vector4d relative = leftProductMatrix(x).transpose() * Eigen::Map<const Eigen::Vector4d>(y);
  const Eigen::Vector3d rotation = rotationVectorFromQuaternion(relative);
  y_minus_x[0] = rotation(0);
  y_minus_x[1] = rotation(1);
  if (free_z_) y_minus_x[2] = rotation(2);
  return rotation.allFinite();
}

bool MountingRotationManifold::MinusJacobian(const double* x, double* jacobian) const {
  // The left inverse of PlusJacobian: 2 [0 I] L(x)ᵀ.
  const Eigen::Matrix<double, 3, 4> full = 2.0 * leftProductMatrix(x).transpose().bottomRows<3>();
  if (free_z_) {
    Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>>{jacobian} = full;
  } else {
    Eigen::Map<Eigen::Matrix<double, 2, 4, Eigen::RowMajor>>{jacobian} = full.topRows<2>();
  }
  return true;
}

}  // namespace doggy::calibration
