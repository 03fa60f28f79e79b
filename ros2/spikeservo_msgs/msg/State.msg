# From idl/spikeservo/msg/State.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::State_.
uint32 episode_id
uint32 step
uint64 episode_seed
uint32 episode_steps
uint32 snn_weights_version
float64 sim_time_s
Vector3 p_w
Vector3 v_w
Quaternion q_wb
Vector3 omega_b
uint8 active_source
uint8 applied_source
Vector3 applied_v_w
float64 applied_yaw_rate_radps
float64[4] motor_pwm
float64[4] rotor_speed_radps
bool terminal
bool crashed
bool out_of_bounds
bool watchdog_active
uint32 missed_deadlines
uint32 rejected_commands
