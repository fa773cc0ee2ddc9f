// The ball–head impact (impact.hpp).

#include "doggy/ball_task/impact.hpp"

namespace doggy::ball_task {

ImpactResult impact(const Eigen::Vector3d& ball_velocity_m_per_s, const Eigen::Vector3d& head_velocity_mps,
                    const Eigen::Vector3d& normal, const ball::ImpactProperties& properties, double ball_mass_kg) {
  ImpactResult result;
  result.rebound_velocity_m_per_s = ball_velocity_m_per_s;
  const Eigen::Vector3d relative = ball_velocity_m_per_s - head_velocity_mps;
  const double normal_speed = relative.dot(normal);
  result.approaching = normal_speed < 0.0;
  if (!result.approaching) return result;  // separating or grazing: no impulse
  const Eigen::Vector3d slip = relative - normal_speed * normal;
  result.normal_impulse_Ns = -ball_mass_kg * (1.0 + properties.normal_restitution) * normal_speed;
  const double bound_Ns = properties.friction_coefficient * result.normal_impulse_Ns;
  result.sticking = ball_mass_kg * slip.norm() <= bound_Ns;
  result.tangential_impulse_Ns = result.sticking ? Eigen::Vector3d(-ball_mass_kg * slip)
                                                 : Eigen::Vector3d(-bound_Ns * slip.normalized());
  result.rebound_velocity_m_per_s += (result.normal_impulse_Ns * normal + result.tangential_impulse_Ns) / ball_mass_kg;
  return result;
}

}  // namespace doggy::ball_task
