# The ball, its impact on the head, the throws and the hitting limits: the shipped defaults of
# robot/ball (docs/ball.md). The thesis says nothing about the ball: every number here is the
# project's estimate unless marked otherwise.
# SI units; every key names its unit. World frame W = the chain's base frame (origin on the
# ground under the yaw axis, z up); "in front" is +x of W (the robot bats to its front along x,
# thesis §5.5). Every key is required; unknown keys are rejected.

ball:
  diameter_m: 0.09                    # foam ball (estimate)
  mass_kg: 0.030                      # (estimate)
  drag_coefficient: 0.4               # c_d of a sphere at Re ~ 1e4..1e5 (estimate)
  air_density_kg_per_m3: 1.2          # air at 20 °C (estimate)
  gravity_m_per_s2: 9.81              # g, pointing along -z of W

impact:                               # foam ball on the Styrofoam head (estimates)
  head_radius_m: 0.20                 # the 40 cm Styrofoam head sphere (thesis §2.1)
  normal_restitution: 0.6             # e: relative normal speed after / before
  friction_coefficient: 0.5           # μ: Coulomb bound of the tangential impulse

throws:
  distance_m: [3.0, 6.0]              # thrower's horizontal distance from the yaw axis
  azimuth_half_range_rad: 0.7854      # thrower within ±45° of +x (inside the yaw range)
  release_height_m: [1.2, 2.0]        # height of the ball's centre at release
  flight_time_s: [0.6, 1.0]           # release to the aim point
  aimed_fraction: 0.8                 # share of throws aimed through the hitting region
  aim_polar_range_rad: [0.0, 0.7]     # aimed: head-centre directions from the pivot, from +z
  aim_azimuth_half_range_rad: 0.6     # aimed: azimuth of that direction about the thrower's
  miss_clearance_m: 0.3               # not aimed: aim point this far outside the contact sphere
  return_target: thrower              # thrower | point: where the rebound should land
  return_target_point_m: [4.0, 0.0, 1.5]  # the target when return_target is point

hitting:
  tracking_time_s: 0.2                # the tracker's first prediction after release (10 frames at 50 Hz)
  lead_time_s: [0.3, 0.7]             # t_d range of a task (thesis §5.5.1)
  max_head_speed_mps: 4.0             # |v_d| bound (estimate: tloc-ls reaches 4.4 m/s from rest in 0.3 s within 2.5 mm, docs/ball.md)
  max_landing_error_m: 0.5            # a hit whose rebound lands farther off is not issued (the
                                      # thrower catches within about half a metre; docs/ball.md)
