# From idl/spikeservo/msg/Features.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::Features_.
uint32 episode_id
uint32 step
uint64 episode_seed
uint32 episode_steps
uint32 snn_weights_version
float32 q
float32 dx
float32 dy
float32 s
float32 gx
float32 gy
bool valid
bool visible
uint32 frames_since_seen
float32[8] corners_px
float64 compute_time_s
