# Batting problem (thesis §5.4): horizon, controller model and cost weights.
#
# Source of every number: thesis §5.4/§5.5 where marked, otherwise the project's estimate
# (docs/parameters.md). Weights make each term dimensionless per sample.
# Every key is required; unknown keys are rejected.
horizon_s: 1.0                      # T; N = T / T_s = 250 steps at T_s = 4 ms (0.1 to 10 s)
model:
  substeps: 2                       # RK4 substeps of the controllers' F, 1 to 16 (2 ms; docs/model.md "Discrete model F"; the model's own default is 4, robot::kDefaultSubsteps)
  input_hold: torque                # thesis: the torque is held; "pwm" models the back EMF in the sample
task_tolerances:
  sphere_distance_m: 0.001          # p_d may be this far off the reachable head sphere
  radial_velocity_mps: 0.001        # v_d may have this much radial component
weights:
  hit_position_per_m2: 1.0e7        # w_p (estimate: random goals within 0.3 mm, docs/reproduce.md)
  hit_velocity_s2_per_m2: 1.0e6     # w_v = w_p / 10 (thesis §5.4.1)
  return_position_per_rad2: 100.0   # w_pr (estimate: with 10 friction holds the joints a few degrees off zero)
  return_velocity_s2_per_rad2: 1.0  # w_vr (estimate)
  return_margin_s: 0.1              # t_m (estimate)
  terminal_scale: 1.0               # terminal cost = return cost (thesis §5.4.3)
  torque_per_Nm2: 1.0e-3            # w_u (estimate)
  vibration_s2_per_rad2: 50.0       # w_vib (thesis §5.5.1)
  joint_barrier:
    weight: 1000.0                  # w_x (estimate: with 100 the thesis TLOC leaves the roll range by 31 mrad on random goals of seed 53, docs/safety.md)
    shape: power                    # power: |z|^(2γ); cosh: (cosh(γz) - 1)/(cosh γ - 1)
    steepness: 8.0                  # γ_x (thesis §5.4.2)
  torque_barrier:
    weight: 500.0                   # α (thesis §5.5.1)
    shape: power
    steepness: 4.0                  # γ_u (estimate)
  command_damping_per_Nm2: 1.0      # δ (estimate: with 1e-2 the thesis' four full steps leave the joint range open loop on the Table 5.1 task, docs/batting-problem.md)
