# Physics service (services/physics). Every key is optional; omitted keys keep the defaults in
# services/physics/include/spikeservo/physics/*.hpp, whose comments cite their sources.
mode: lockstep            # lockstep (training/evaluation) | realtime (paced to the wall clock)
physics_rate_hz: 1000     # Bullet fixed step
control_period_s: 0.04    # 25 Hz control steps; State(k) is published every period
max_steps: 100000         # longest episode accepted
trim_thrust_base_to_hover: true  # use this model's hover PWM as the firmware thrust base (docs/physics.md)
board_collides: true      # false: the marker board is a picture only, nothing to hit (a counterfactual, docs/results.md)

lockstep:
  command_deadline_s: 1.0   # wall-clock wait for Command(k) before the watchdog flies the step
  motors_off_after_s: 0.0   # simulated time without commands before the motors stop (0 = never)
  max_steps_per_s: 0        # cap on wall-clock step rate (0 = as fast as the sources answer)
  source_lost_after_missed_steps: 25  # missed deadlines in a row that end the episode as source_lost (0 = never)
  await_features: false     # also wait for the camera's Features(k) before stepping (deploy/train.sh and the up.sh train profile turn it on)

realtime:                   # firmware commander watchdog
  level_after_s: 0.5
  motors_off_after_s: 2.0

command_limits:             # anything beyond is rejected, never applied
  v_max_mps: [1.0, 1.0, 1.0]
  yaw_rate_max_radps: 3.49

vehicle:                    # Crazyflie 2.x (gym-pybullet-drones cf2x.urdf, CrazySim rotor model)
  mass_kg: 0.027
  inertia_diag_kgm2: [1.4e-5, 1.4e-5, 2.17e-5]
  arm_length_m: 0.0397
  collision_radius_m: 0.06
  collision_height_m: 0.025
  drag_coefficient_kg_per_rad: [9.1785e-7, 9.1785e-7, 10.311e-7]
  motor:
    pwm_to_speed_slope_radps: 0.04076521
    pwm_to_speed_offset_radps: 380.8359
    min_spinning_pwm: 1000
    max_speed_radps: 3052
    thrust_coefficient_N_per_radps2: 1.7965e-8
    moment_coefficient_m: 0.005964552
    time_constant_up_s: 0.0125
    time_constant_down_s: 0.025

controller:                 # Crazyflie firmware cf2 defaults (platform_defaults_cf2.h)
  velocity_rate_hz: 100
  attitude_rate_hz: 500
  vx: {kp: 25, ki: 1, kd: 0, integration_limit: 5000, output_limit: 22}
  vy: {kp: 25, ki: 1, kd: 0, integration_limit: 5000, output_limit: 22}
  vz: {kp: 25, ki: 15, kd: 0, integration_limit: 5000, output_limit: 32.767}
  max_tilt_deg: 20
  thrust_scale: 1000
  thrust_base_pwm: 36000
  thrust_min_pwm: 20000
  roll: {kp: 6, ki: 3, kd: 0, integration_limit: 20}
  pitch: {kp: 6, ki: 3, kd: 0, integration_limit: 20}
  yaw: {kp: 6, ki: 1, kd: 0.35, integration_limit: 360}
  roll_rate: {kp: 250, ki: 500, kd: 2.5, integration_limit: 33.3, output_limit: 32767, d_filter_cutoff_hz: 30}
  pitch_rate: {kp: 250, ki: 500, kd: 2.5, integration_limit: 33.3, output_limit: 32767, d_filter_cutoff_hz: 30}
  yaw_rate: {kp: 120, ki: 16.7, kd: 0, integration_limit: 166.7, output_limit: 32767}
