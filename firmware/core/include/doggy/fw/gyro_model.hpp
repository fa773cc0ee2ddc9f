#pragma once
// The gyroscopes' measurement model on the flexible-bearing chain, in float32 for the Kalman
// filter (thesis eq. (4.5), (4.6), (4.17)): each IMU reads its frame's angular velocity
//   ω_1 = R_1 G_1(q_fb) q̇_fb + b_1   (IMU I1 on the yaw body J1')
//   ω_2 = R_2 G_2(q_fb) q̇_fb + b_2   (IMU I2 in the head EOF)
// with R_k the mounting rotation and b_k the bias. G_k(q_fb) maps the five link rates
// (q̇_b1, q̇_b2, q̇1, q̇2, q̇3) to the frame's angular velocity in its own coordinates; it is the
// same map as robot's bodyAngularVelocityMap / headAngularVelocityMap (kinematics.hpp), computed
// here from the shared fixed rotations (chain_rotations.hpp), and tested against it.

#include "doggy/fw/messages.hpp"

namespace doggy::fw {

/// sin and cos of `angle_rad` in float: Cody–Waite reduction by π/2 and minimax-free Taylor
/// polynomials on [−π/4, π/4], |error| < 4e-7 for |angle| < 1e4 rad. About 30 instructions on a
/// Cortex-M4F, a fraction of newlib's sinf + cosf.
void sinCos(float angle_rad, float& sine, float& cosine);

/// The angular-velocity maps G_1 (yaw body, columns 3 and 4 zero) and G_2 (head) at q_fb.
struct GyroMaps {
  float body[3][kBearingLinkCoordinates];
  float head[3][kBearingLinkCoordinates];
};
GyroMaps gyroMaps(const float q_fb_rad[kBearingLinkCoordinates]);

}  // namespace doggy::fw
