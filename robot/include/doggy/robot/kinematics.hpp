#pragma once
// Doggy's kinematics: the Appendix A chain for the rigid model (3 joints, eq. (3.1)) and for the
// flexible-bearing model (2 bearing joints + 3 joints, eq. (3.15)), with the closed forms the
// thesis prints for checking, the head velocity (eq. (5.6)) and the gyro maps (eq. (4.5), (4.6)).

#include "doggy/robot/parameters.hpp"
#include "doggy/robot/serial_chain.hpp"

namespace doggy::robot {

using RigidChain = SerialChain<3>;    // joints (q1 yaw, q2 pitch, q3 roll)
using BearingChain = SerialChain<5>;  // joints (q_b1, q_b2, q1, q2, q3), eq. (3.16)

/// Index of the yaw joint in a chain's joint vector: 0 rigid, 2 with the bearing.
template <int N>
constexpr int yawJointIndex() {
  static_assert(N == 3 || N == 5, "Doggy chains have 3 or 5 joints");
  return N - 3;
}

/// The rigid chain W→J1→J2→J3→EOF (eq. (A.3)–(A.7)) with the inertial parts of `parameters`.
RigidChain makeRigidChain(const RobotParameters& parameters);

/// The chain with the two bearing joints replacing W→J1 (eq. (A.10)–(A.12)).
BearingChain makeBearingChain(const RobotParameters& parameters);

template <int N>
SerialChain<N> makeChain(const RobotParameters& parameters) {
  if constexpr (N == 3) {
    return makeRigidChain(parameters);
  } else {
    return makeBearingChain(parameters);
  }
}

/// Head centre of eq. (3.1), closed form, metres. q = (yaw, pitch, roll).
Eigen::Vector3d headPositionClosedForm(const Geometry& geometry, const Eigen::Vector3d& q);

/// Head centre of eq. (3.15) with the z-row typo corrected (s_2 → s_1; docs/parameters.md,
/// "Thesis typos").
/// q_fb = (q_b1, q_b2, yaw, pitch, roll).
Eigen::Vector3d headPositionClosedForm(const Geometry& geometry,
                                       const Eigen::Matrix<double, 5, 1>& q_fb);

/// Centre of the sphere of reachable head positions: the point where the pitch and roll axes
/// meet, (0, 0, 1.0132) m for the shipped geometry.
Eigen::Vector3d pitchRollPivot(const Geometry& geometry);

/// Head velocity f_vel = (∂f_kin/∂q) q̇, eq. (5.6).
template <int N>
Eigen::Vector3d headVelocity(const SerialChain<N>& chain,
                             const typename SerialChain<N>::JointVector& q,
                             const typename SerialChain<N>::JointVector& qd) {
  return chain.headJacobian(q) * qd;
}

/// Maps joint velocities to the angular velocity of the yaw body (frame J1', where IMU I1 sits)
/// in that frame's own coordinates: ω = G(q) q̇ (the bracket of eq. (4.5); A.14/A.15 check it).
template <int N>
Eigen::Matrix<double, 3, N> bodyAngularVelocityMap(const SerialChain<N>& chain,
                                                   const typename SerialChain<N>::JointVector& q) {
  const auto poses = chain.poses(q);
  constexpr int yaw = yawJointIndex<N>();
  return poses.rotation[static_cast<std::size_t>(yaw)].transpose() * SerialChain<N>::angularJacobian(poses, yaw);
}

/// Maps joint velocities to the angular velocity of the head frame EOF (where IMU I2 sits) in
/// the EOF coordinates (the bracket of eq. (4.6); A.16/A.17 check it).
template <int N>
Eigen::Matrix<double, 3, N> headAngularVelocityMap(const SerialChain<N>& chain,
                                                   const typename SerialChain<N>::JointVector& q) {
  const auto poses = chain.poses(q);
  return poses.head.linear().transpose() * SerialChain<N>::angularJacobian(poses, N - 1);
}

}  // namespace doggy::robot
