# From idl/spikeservo/msg/SnnTelemetry.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::SnnTelemetry_.
uint32 episode_id
uint32 step
float32 mean_rate
uint32 spike_count
uint32 weights_version
float32[3] v_cmd
float64 compute_time_s
