#pragma once
// Where the stereo camera is: each camera's pose in the world frame W (the chain's base frame,
// on the ground at the robot's centre, thesis §2.5) through the flexible-bearing chain of
// thesis eq. (3.15)/(A.10)–(A.12): W → bearing joints q_b1, q_b2 → yaw joint q1 → the yaw body
// J1', which carries the cameras (thesis §2.1). The bearing deflects the yaw body, so it moves
// the image; thesis §4.4 estimates q_b for exactly this reason.

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "doggy/robot/kinematics.hpp"
#include "doggy/robot/parameters.hpp"

namespace doggy::perception {

/// A camera with its pose: its parameters and T_W_C, which maps camera coordinates (OpenCV's
/// frame: x right, y down, z along the optical axis) to world coordinates.
struct PosedCamera {
  robot::CameraParameters parameters;
  Eigen::Isometry3d world_from_camera = Eigen::Isometry3d::Identity();
};

/// Both cameras of the rig at one instant.
struct StereoPose {
  PosedCamera left;
  PosedCamera right;
};

/// R_J1'_C of a camera mounted with `pan_tilt_roll_rad` (robot::CameraParameters): the camera's
/// axes in yaw-body coordinates, R_z(pan) R_y(−tilt) R_x(roll) R_0.
Eigen::Matrix3d mountRotation(const Eigen::Vector3d& pan_tilt_roll_rad);

/// The angles of a mount rotation (inverse of mountRotation for |tilt| < π/2).
Eigen::Vector3d panTiltRollOf(const Eigen::Matrix3d& yaw_body_from_camera);

/// T_J1'_C: camera coordinates to yaw-body coordinates.
Eigen::Isometry3d yawBodyFromCamera(const robot::CameraParameters& camera);

/// The camera poses of a rig as the yaw joint and the bearing move. Holds the bearing chain of
/// the parameter file, so it is built once and queried every frame.
class RigKinematics {
 public:
  /// `parameters.cameras` must be set (robot::RobotParameters::requireCameras); throws
  /// std::invalid_argument otherwise.
  explicit RigKinematics(const robot::RobotParameters& parameters);

  /// T_W_J1': the yaw body's pose for the yaw angle q1 and the bearing angles (q_b1, q_b2).
  Eigen::Isometry3d worldFromYawBody(double yaw_rad, const Eigen::Vector2d& bearing_rad) const;

  /// Both cameras' poses in W for the yaw angle q1 and the bearing angles (q_b1, q_b2).
  StereoPose cameraPoses(double yaw_rad, const Eigen::Vector2d& bearing_rad) const;

  const robot::CameraRigParameters& rig() const { return rig_; }

 private:
  robot::BearingChain chain_;
  robot::CameraRigParameters rig_;
};

}  // namespace doggy::perception
