#pragma once
// The fixed rotations of Doggy's kinematic chain (thesis Appendix A), defined once for the robot
// model (double, robot/src/kinematics.cpp) and the firmware's gyro model (float,
// gyro_model.hpp). Row-major 3 × 3, entries −1, 0 or 1: each maps a frame's axes onto the
// previous frame's. Every joint turns about its frame's z axis (serial_chain.hpp).

namespace doggy::fw {

using FixedRotation = signed char[9];

/// J1 → J2 of eq. (A.5) (yaw body to pitch).
inline constexpr FixedRotation kYawToPitchRotation = {1, 0, 0, 0, 0, 1, 0, -1, 0};
/// J2 → J3 of eq. (A.6) (pitch to roll).
inline constexpr FixedRotation kPitchToRollRotation = {0, 0, -1, 0, 1, 0, 1, 0, 0};
/// J3 → EOF of eq. (A.7) (roll to head).
inline constexpr FixedRotation kRollToHeadRotation = {0, 1, 0, 0, 0, -1, -1, 0, 0};
/// W → JB1 of eq. (A.10) (world to the first bearing joint).
inline constexpr FixedRotation kWorldToBearing1Rotation = {1, 0, 0, 0, 0, 1, 0, -1, 0};
/// JB1 → JB2 of eq. (A.11).
inline constexpr FixedRotation kBearing1ToBearing2Rotation = {0, 0, -1, 0, 1, 0, 1, 0, 0};
/// JB2 → J1 of eq. (A.12) (second bearing joint to the yaw joint).
inline constexpr FixedRotation kBearing2ToYawRotation = {0, 1, 0, 0, 0, -1, -1, 0, 0};

}  // namespace doggy::fw
