#pragma once
// A Crazyflie 2.x-class quadrotor. Defaults and their sources:
//  - mass, arm, inertia, collision cylinder: gym-pybullet-drones assets/cf2x.urdf;
//  - rotor map PWM -> speed, thrust and yaw-moment constants, maximum speed and the motor time
//    constants: CrazySim (Gazebo SITL for the Crazyflie firmware), crazyflie model SDF/plugin;
//  - rotor-speed-proportional linear drag: gym-pybullet-drones BaseAviary._drag (DRAG_COEFF_XY/Z).
// See docs/physics.md for the equations.

#include "spikeservo/common/config.hpp"

#include <Eigen/Core>

namespace spikeservo::physics {

struct MotorParams {
  double pwm_to_speed_slope_radps = 0.04076521;  // omega = slope * pwm + offset [rad/s per PWM]
  double pwm_to_speed_offset_radps = 380.8359;   // [rad/s]
  double min_spinning_pwm = 1000.0;              // below this the rotor stops [PWM]
  double max_speed_radps = 3052.0;
  double thrust_coefficient_N_per_radps2 = 1.7965e-8;  // thrust = k * omega^2 [N]
  double moment_coefficient_m = 0.005964552;           // yaw moment = c * thrust [N m]
  double time_constant_up_s = 0.0125;                  // first-order lag while speeding up
  double time_constant_down_s = 0.025;                 // and while slowing down

  template <class V>
  void visit(V& v) {
    v("pwm_to_speed_slope_radps", pwm_to_speed_slope_radps);
    v("pwm_to_speed_offset_radps", pwm_to_speed_offset_radps);
    v("min_spinning_pwm", min_spinning_pwm);
    v("max_speed_radps", max_speed_radps);
    v("thrust_coefficient_N_per_radps2", thrust_coefficient_N_per_radps2);
    v("moment_coefficient_m", moment_coefficient_m);
    v("time_constant_up_s", time_constant_up_s);
    v("time_constant_down_s", time_constant_down_s);
  }
  void validate(const config::Checker& at) const;
};

struct VehicleParams {
  double mass_kg = 0.027;
  Eigen::Vector3d inertia_diag_kgm2{1.4e-5, 1.4e-5, 2.17e-5};  // principal moments about B x, y, z
  double arm_length_m = 0.0397;        // centre of mass to rotor axis; rotors at 45 deg (X layout)
  double collision_radius_m = 0.06;    // collision cylinder about B z
  double collision_height_m = 0.025;
  // Linear drag force in B: F = -drag_coefficient (elementwise) * (sum of rotor speeds) * v_B.
  Eigen::Vector3d drag_coefficient_kg_per_rad{9.1785e-7, 9.1785e-7, 10.311e-7};
  MotorParams motor;

  template <class V>
  void visit(V& v) {
    v("mass_kg", mass_kg);
    v("inertia_diag_kgm2", inertia_diag_kgm2);
    v("arm_length_m", arm_length_m);
    v("collision_radius_m", collision_radius_m);
    v("collision_height_m", collision_height_m);
    v("drag_coefficient_kg_per_rad", drag_coefficient_kg_per_rad);
    v("motor", motor);
  }
  void validate(const config::Checker& at) const;
};

}  // namespace spikeservo::physics
