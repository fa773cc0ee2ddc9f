#pragma once
// The impact of the ball on the head: one instantaneous impulse J at the contact, with
//   normal restitution   (v_b' − v_h)·n = −e (v_b − v_h)·n,
//   Coulomb friction     |J_t| ≤ μ J_n,
// the ball a point mass (its spin and the Magnus force are neglected), the head's velocity v_h
// unchanged (the 30 g ball against the robot's kilograms: the reaction on the robot is
// neglected). With u = v_b − v_h, u_n = u·n < 0 (approaching), u_t = u − u_n n:
//   J_n = −m (1 + e) u_n;
//   sticking, if m |u_t| ≤ μ J_n:  J_t = −m u_t          (the tangential slip stops);
//   sliding otherwise:             J_t = −μ J_n u_t/|u_t| (the bound, against the slip);
//   v_b' = v_b + (J_n n + J_t)/m.

#include <Eigen/Core>

#include "doggy/ball/ball_parameters.hpp"

namespace doggy::ball_task {

struct ImpactResult {
  Eigen::Vector3d rebound_velocity_m_per_s = Eigen::Vector3d::Zero();
  double normal_impulse_Ns = 0.0;                                  ///< J_n ≥ 0
  Eigen::Vector3d tangential_impulse_Ns = Eigen::Vector3d::Zero();  ///< J_t ⟂ n
  bool sticking = true;  ///< the tangential slip stopped (inside the friction cone)
  bool approaching = false;  ///< u_n < 0; otherwise there is no impact and v_b' = v_b
};

/// The rebound of a ball of mass `ball_mass_kg` at velocity `ball_velocity` from the head moving
/// at `head_velocity`; `normal` is the unit contact normal from the head towards the ball.
ImpactResult impact(const Eigen::Vector3d& ball_velocity_m_per_s, const Eigen::Vector3d& head_velocity_mps,
                    const Eigen::Vector3d& normal, const ball::ImpactProperties& properties, double ball_mass_kg);

}  // namespace doggy::ball_task
