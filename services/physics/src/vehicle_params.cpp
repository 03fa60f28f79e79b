#include "spikeservo/physics/vehicle_params.hpp"

namespace spikeservo::physics {

void MotorParams::validate(const config::Checker& at) const {
  at.positive("pwm_to_speed_slope_radps", pwm_to_speed_slope_radps);
  at.non_negative("pwm_to_speed_offset_radps", pwm_to_speed_offset_radps);
  at.in_range("min_spinning_pwm", min_spinning_pwm, 0.0, 65535.0);
  at.positive("max_speed_radps", max_speed_radps);
  at.positive("thrust_coefficient_N_per_radps2", thrust_coefficient_N_per_radps2);
  at.non_negative("moment_coefficient_m", moment_coefficient_m);
  at.positive("time_constant_up_s", time_constant_up_s);
  at.positive("time_constant_down_s", time_constant_down_s);
}

void VehicleParams::validate(const config::Checker& at) const {
  at.in_range("mass_kg", mass_kg, 1e-3, 10.0);
  at.all_positive("inertia_diag_kgm2", inertia_diag_kgm2);
  at.in_range("arm_length_m", arm_length_m, 1e-3, 1.0);
  at.in_range("collision_radius_m", collision_radius_m, 1e-3, 1.0);
  at.in_range("collision_height_m", collision_height_m, 1e-3, 1.0);
  at.all_non_negative("drag_coefficient_kg_per_rad", drag_coefficient_kg_per_rad);
  motor.validate(at.at("motor"));
}

}  // namespace spikeservo::physics
