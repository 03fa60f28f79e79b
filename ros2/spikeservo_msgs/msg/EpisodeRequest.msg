# From idl/spikeservo/msg/EpisodeRequest.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::EpisodeRequest_.
uint32 episode_id
uint64 seed
Vector3 p0_w
float64 yaw0_rad
uint32 num_steps
uint8 source
uint8[] source_schedule
uint32 snn_weights_version
