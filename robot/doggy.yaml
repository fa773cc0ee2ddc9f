# Doggy robot parameters: the shipped defaults.
#
# Source of every number: docs/parameters.md ("thesis" = stated in the thesis,
# "estimate" = the project's physically consistent estimate until a calibration replaces it).
# SI units on the link side (θ is the motor angle after the gear); every key names its unit.
# Derived constants (k_pwm, k_mi, Δp_max, τ_lim, P_max) are computed from these, never stored.
# Every key is required (the cameras section excepted); unknown keys are rejected.

sample_time_s: 0.004                  # T_s, 250 Hz microcontroller loop (thesis §2.6)

geometry:                             # Appendix A chain (thesis eq. (A.4)-(A.7))
  base_to_yaw_m: 0.7798               # W -> J1, z
  yaw_to_pitch_forward_m: 0.1714      # J1 -> J2, -y
  yaw_to_pitch_up_m: 0.2334           # J1 -> J2, z
  pitch_to_roll_x_m: 0.0549           # J2 -> J3, x
  pitch_to_roll_z_m: 0.1714           # J2 -> J3, z
  roll_to_head_m: 1.010069            # J3 -> head centre: radius of the reachable sphere

motor:                                # identical scooter motors on all joints (thesis §2.3)
  supply_voltage_V: 32.0              # U_max (thesis)
  resistance_ohm: 1.28                # R_m, eq. (2.5) (thesis)
  current_limit_A: 5.0                # I_max, §2.3.1 (thesis; driver chip limit 7 A)
  back_emf_pwm_s_per_rad: 0.15959     # k_pv, eq. (2.4), link-side velocity (thesis)
  gear_ratio: 42.091836734693878      # r_g = 75/14 * 110/14, eq. (2.1) (thesis)
  brake_resistance_ohm: 10.0          # braking resistor of §2.3.2 (estimate: 102 W at full duty)

joints:                               # [yaw, pitch, roll]
  motor_inertia_kgm2: [0.30, 0.25, 0.25]          # b_m, link side (estimate)
  belt_stiffness_Nm_per_rad: [200.0, 230.0, 230.0] # k_s (estimate: resonance near 5-6 Hz)
  belt_damping_Nms_per_rad: [1.5, 1.2, 1.2]       # d_s (estimate: damping ratio about 0.1)
  coulomb_friction_Nm: [1.8, 1.2, 1.0]            # μ_fm (estimate: 5-7 % of τ_lim)
  friction_sigmoid_slope_s_per_rad: 400.0         # eq. (3.14) (thesis)
  lower_limit_rad: [-2.6179938779914944, -1.0471975511965976, -0.6108652381980153]  # -150°, -60°, -35° (estimate)
  upper_limit_rad: [2.6179938779914944, 1.0471975511965976, 0.6108652381980153]     # +150°, +60°, +35°

bearing:                              # flexible yaw bearing, [about JB1, about JB2] (thesis §3.3)
  stiffness_Nm_per_rad: [8000.0, 8000.0]   # k_b (estimate: oscillation near 15 Hz)
  damping_Nms_per_rad: [8.0, 8.0]          # d_b (estimate: damping ratio about 0.05)

# Rigid parts of the three moving bodies. `frame` is the joint frame the part moves with (after
# that joint's rotation); com_m and the inertia about the centre of mass are in its coordinates.
# inertia_about_com_kgm2 = [Ixx, Iyy, Izz, Ixy, Ixz, Iyz]. The link inertia M(q) follows from
# these along the chain (the thesis took it from CAD). All estimates.
parts:
  - name: yaw_body                    # plates, two motors, stereo camera; COM on the yaw axis
    frame: yaw
    mass_kg: 6.0
    com_m: [0.0, 0.0, 0.15]
    inertia_about_com_kgm2: [0.20, 0.20, 0.25, 0.0, 0.0, 0.0]
  - name: pitch_body                  # roll motor and gear, at the pitch/roll pivot
    frame: pitch
    mass_kg: 1.2
    com_m: [0.0, 0.0, 0.1714]
    inertia_about_com_kgm2: [0.02, 0.02, 0.01, 0.0, 0.0, 0.0]
  - name: carbon_rod                  # 0.12 kg uniform over 1.01 m from the pivot (along -y)
    frame: roll
    mass_kg: 0.12
    com_m: [0.0, -0.5050345, 0.0549]
    inertia_about_com_kgm2: [0.010202394, 0.0, 0.010202394, 0.0, 0.0, 0.0]
  - name: head                        # 40 cm Styrofoam sphere, solid, r = 0.20 m
    frame: roll
    mass_kg: 0.40
    com_m: [0.0, -1.010069, 0.0549]
    inertia_about_com_kgm2: [0.0064, 0.0064, 0.0064, 0.0, 0.0, 0.0]

plant_effects:                        # only a plant may switch these on (model-mismatch studies)
  static_friction_Nm: [2.3, 1.6, 1.3]      # break-away friction μ_s (estimate: 1.3 μ_fm)
  stribeck_velocity_rad_per_s: 0.02        # v_s of the Stribeck curve (estimate)

sensors:
  encoder_counts_per_motor_rev: 2000       # 500-line quadrature: 7.46e-5 rad on the link side
  body_gyro:                               # IMU I1 on body 1, eq. (4.5)
    mounting_rotation_rad: [0.020, -0.015, 0.010]   # rotation vector from CAD (estimate, ~1°)
    bias_rad_per_s: [0.004, -0.006, 0.003]          # constant bias (estimate, < 0.01)
    noise_std_rad_per_s: 0.002                      # white noise per sample (estimate)
  head_gyro:                               # IMU I2 in the head, eq. (4.6)
    mounting_rotation_rad: [-0.010, 0.025, 0.015]
    bias_rad_per_s: [-0.005, 0.007, 0.002]
    noise_std_rad_per_s: 0.002

# The stereo camera on the yaw body (thesis §2.5: two synchronised cameras at 50 Hz; the rest are
# estimates of a typical rig, docs/perception.md). Optional: a file without it loads, but the
# perception commands refuse it. Camera frame C as in OpenCV: x right in the image, y down, z the
# optical axis. position_m is the camera centre in the yaw body frame J1' (x forward, where the
# throwers stand, thesis §5.5.4; y to the left; z up along the yaw axis). pan_tilt_roll_rad:
# R_J1'_C = R_z(pan) R_y(-tilt) R_x(roll) R_0, R_0 looking forward; tilt > 0 looks up.
cameras:
  frame_rate_Hz: 50.0                 # thesis §2.5
  exposure_s: 0.004                   # estimate: short enough that a 10 m/s ball smears 4 cm
  left:
    image_size_px: [640, 480]         # estimate: VGA
    focal_length_px: [492.0, 491.2]   # estimate: 66° horizontal, 52° vertical field of view
    principal_point_px: [322.4, 237.1]               # estimate: a few px off the centre
    distortion_k1_k2_p1_p2_k3: [-0.118, 0.081, 0.0006, -0.0004, -0.012]  # estimate: mild barrel
    position_m: [0.12, 0.125, 0.18]   # estimate: 0.25 m baseline, 0.96 m above the ground
    pan_tilt_roll_rad: [0.0, 0.4363323129985824, 0.0]  # estimate: 25° up (throwers and flight in view)
  right:
    image_size_px: [640, 480]
    focal_length_px: [489.6, 489.1]
    principal_point_px: [317.9, 241.8]
    distortion_k1_k2_p1_p2_k3: [-0.112, 0.074, -0.0005, 0.0003, -0.010]
    position_m: [0.12, -0.125, 0.18]
    pan_tilt_roll_rad: [-0.0035, 0.439, 0.0025]      # estimate: mounted within 0.3° of the left

# The microphones on the yaw body (thesis §6.2: a stereo microphone, the direction from the time
# difference by eq. (6.1); docs/sound.md). Optional like the cameras: a file without it loads, but
# the sound commands refuse it. positions_m in the yaw body frame J1' as the cameras' (x forward,
# y left, z up), so the microphones turn with the yaw joint q1: [left, right], optionally a third
# one. Exactly one of speed_of_sound_mps and air_temperature_C (c = 331.3 sqrt(1 + T/273.15) m/s).
microphones:
  sample_rate_Hz: 48000.0             # estimate: a common USB audio interface rate
  air_temperature_C: 20.0             # estimate: indoors; c = 343.2 m/s
  positions_m:
    - [0.05, 0.15, 0.25]              # left (estimate: 0.30 m apart, beside the cameras, 1.03 m up)
    - [0.05, -0.15, 0.25]             # right
