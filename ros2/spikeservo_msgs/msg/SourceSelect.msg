# From idl/spikeservo/msg/SourceSelect.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::SourceSelect_.
uint8 source
uint32 episode_id
int64 effective_step
string<=64 requested_by
