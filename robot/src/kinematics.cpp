#include "doggy/robot/kinematics.hpp"

#include <cmath>

#include "doggy/fw/chain_rotations.hpp"

namespace doggy::robot {
namespace {

Eigen::Isometry3d makeTransform(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = rotation;
  t.translation() = translation;
  return t;
}

// A fixed rotation of the chain (firmware/core chain_rotations.hpp: one table for the robot model
// and the firmware's gyro model).
Eigen::Matrix3d rows(const fw::FixedRotation& r) {
  Eigen::Matrix3d m;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) m(i, j) = r[3 * i + j];
  }
  return m;
}

// eq. (A.5): J1 → J2.
Eigen::Isometry3d yawToPitch(const Geometry& g) {
  return makeTransform(rows(fw::kYawToPitchRotation),
                       {0.0, -g.yaw_to_pitch_forward_m, g.yaw_to_pitch_up_m});
}
// eq. (A.6): J2 → J3.
Eigen::Isometry3d pitchToRoll(const Geometry& g) {
  return makeTransform(rows(fw::kPitchToRollRotation),
                       {g.pitch_to_roll_x_m, 0.0, g.pitch_to_roll_z_m});
}
// eq. (A.7): J3 → EOF. The z entry (54.9 mm) is the same offset as J2→J3's x entry: it brings the
// head back onto the pitch axis' plane, so pitch and roll axes meet at one pivot.
Eigen::Isometry3d rollToHead(const Geometry& g) {
  return makeTransform(rows(fw::kRollToHeadRotation),
                       {0.0, -g.roll_to_head_m, g.pitch_to_roll_x_m});
}

template <int N>
std::vector<ChainBody> chainBodies(const RobotParameters& parameters) {
  std::vector<ChainBody> bodies;
  bodies.reserve(parameters.parts.size());
  for (const InertialPart& part : parameters.parts) {
    ChainBody body;
    body.joint = yawJointIndex<N>() + static_cast<int>(part.frame);
    body.mass_kg = part.mass_kg;
    body.com_m = part.com_m;
    body.inertia_about_com_kgm2 = part.inertia_about_com_kgm2;
    bodies.push_back(body);
  }
  return bodies;
}

}  // namespace

RigidChain makeRigidChain(const RobotParameters& parameters) {
  const Geometry& g = parameters.geometry;
  RigidChain::FixedTransforms fixed = {
      makeTransform(Eigen::Matrix3d::Identity(), {0.0, 0.0, g.base_to_yaw_m}),  // eq. (A.4)
      yawToPitch(g), pitchToRoll(g), rollToHead(g)};
  return RigidChain(fixed, chainBodies<3>(parameters));
}

BearingChain makeBearingChain(const RobotParameters& parameters) {
  const Geometry& g = parameters.geometry;
  BearingChain::FixedTransforms fixed = {
      makeTransform(rows(fw::kWorldToBearing1Rotation), {0.0, 0.0, g.base_to_yaw_m}),  // eq. (A.10)
      makeTransform(rows(fw::kBearing1ToBearing2Rotation), Eigen::Vector3d::Zero()),  // eq. (A.11)
      makeTransform(rows(fw::kBearing2ToYawRotation), Eigen::Vector3d::Zero()),      // eq. (A.12)
      yawToPitch(g), pitchToRoll(g), rollToHead(g)};
  return BearingChain(fixed, chainBodies<5>(parameters));
}

Eigen::Vector3d headPositionClosedForm(const Geometry& geometry, const Eigen::Vector3d& q) {
  const double c1 = std::cos(q(0)), s1 = std::sin(q(0));
  const double c2 = std::cos(q(1)), s2 = std::sin(q(1));
  const double c3 = std::cos(q(2)), s3 = std::sin(q(2));
  const double l = geometry.roll_to_head_m;
  return {(c1 * s2 * c3 - s1 * s3) * l, (s1 * s2 * c3 + c1 * s3) * l,
          l * c2 * c3 + geometry.base_to_yaw_m + geometry.yaw_to_pitch_up_m};
}

Eigen::Vector3d headPositionClosedForm(const Geometry& geometry,
                                       const Eigen::Matrix<double, 5, 1>& q_fb) {
  const double cb1 = std::cos(q_fb(0)), sb1 = std::sin(q_fb(0));
  const double cb2 = std::cos(q_fb(1)), sb2 = std::sin(q_fb(1));
  const double c1 = std::cos(q_fb(2)), s1 = std::sin(q_fb(2));
  const double c2 = std::cos(q_fb(3)), s2 = std::sin(q_fb(3));
  const double c3 = std::cos(q_fb(4)), s3 = std::sin(q_fb(4));
  const double l = geometry.roll_to_head_m;
  const double h = geometry.yaw_to_pitch_up_m;
  return {h * sb1 * cb2 + l * (c3 * (s2 * (cb1 * c1 - sb1 * sb2 * s1) + sb1 * cb2 * c2) -
                               s3 * (cb1 * s1 + sb1 * sb2 * c1)),
          h * sb2 + l * (c3 * (sb2 * c2 + cb2 * s1 * s2) + cb2 * c1 * s3),
          h * cb1 * cb2 +
              l * (s3 * (sb1 * s1 - cb1 * sb2 * c1) - c3 * (s2 * (sb1 * c1 + cb1 * sb2 * s1) - cb1 * cb2 * c2)) +
              geometry.base_to_yaw_m};
}

Eigen::Vector3d pitchRollPivot(const Geometry& geometry) {
  return {0.0, 0.0, geometry.base_to_yaw_m + geometry.yaw_to_pitch_up_m};
}

}  // namespace doggy::robot
