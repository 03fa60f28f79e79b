# From idl/spikeservo/msg/Command.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::Command_.
uint8 SOURCE_NONE=0
uint8 SOURCE_EXPERT=1
uint8 SOURCE_SNN=2
uint8 SOURCE_EXTERNAL=3

uint32 episode_id
uint32 step
uint8 source
Vector3 v_w
float64 yaw_rate_radps
