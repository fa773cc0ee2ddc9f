#include "doggy/perception/camera_geometry.hpp"

#include <cmath>
#include <stdexcept>

namespace doggy::perception {
namespace {

// R_0: the camera looking along +x of the yaw body (forward), image x along −y, image y along −z.
Eigen::Matrix3d forwardLooking() {
  Eigen::Matrix3d r;
  r << 0.0, 0.0, 1.0,  //
      -1.0, 0.0, 0.0,  //
      0.0, -1.0, 0.0;
  return r;
}

}  // namespace

Eigen::Matrix3d mountRotation(const Eigen::Vector3d& pan_tilt_roll_rad) {
  const Eigen::AngleAxisd pan(pan_tilt_roll_rad[0], Eigen::Vector3d::UnitZ());
  const Eigen::AngleAxisd tilt(-pan_tilt_roll_rad[1], Eigen::Vector3d::UnitY());
  const Eigen::AngleAxisd roll(pan_tilt_roll_rad[2], Eigen::Vector3d::UnitX());
  return (pan * tilt * roll).toRotationMatrix() * forwardLooking();
}

Eigen::Vector3d panTiltRollOf(const Eigen::Matrix3d& yaw_body_from_camera) {
  // M = R_z(a) R_y(b) R_x(c) with b = −tilt: the ZYX Euler angles of M R_0ᵀ.
  const Eigen::Matrix3d m = yaw_body_from_camera * forwardLooking().transpose();
  const double pan = std::atan2(m(1, 0), m(0, 0));
  const double b = std::atan2(-m(2, 0), std::hypot(m(2, 1), m(2, 2)));
  const double roll = std::atan2(m(2, 1), m(2, 2));
  return {pan, -b, roll};
}

Eigen::Isometry3d yawBodyFromCamera(const robot::CameraParameters& camera) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = mountRotation(camera.pan_tilt_roll_rad);
  t.translation() = camera.position_m;
  return t;
}

RigKinematics::RigKinematics(const robot::RobotParameters& parameters)
    : chain_(robot::makeBearingChain(parameters)) {
  if (!parameters.cameras) throw std::invalid_argument("RigKinematics: the parameters have no cameras section");
  rig_ = *parameters.cameras;
}

Eigen::Isometry3d RigKinematics::worldFromYawBody(double yaw_rad, const Eigen::Vector2d& bearing_rad) const {
  // Pitch and roll come after the yaw body in the chain and do not move it.
  robot::BearingChain::JointVector q = robot::BearingChain::JointVector::Zero();
  q[0] = bearing_rad[0];
  q[1] = bearing_rad[1];
  q[robot::yawJointIndex<5>()] = yaw_rad;
  const robot::BearingChain::Poses poses = chain_.poses(q);
  constexpr auto kYaw = static_cast<std::size_t>(robot::yawJointIndex<5>());
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = poses.rotation[kYaw];
  t.translation() = poses.origin_m[kYaw];
  return t;
}

StereoPose RigKinematics::cameraPoses(double yaw_rad, const Eigen::Vector2d& bearing_rad) const {
  const Eigen::Isometry3d body = worldFromYawBody(yaw_rad, bearing_rad);
  return {{rig_.left, body * yawBodyFromCamera(rig_.left)}, {rig_.right, body * yawBodyFromCamera(rig_.right)}};
}

}  // namespace doggy::perception
