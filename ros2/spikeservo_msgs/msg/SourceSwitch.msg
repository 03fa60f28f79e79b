# From idl/spikeservo/msg/SourceSwitch.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::SourceSwitch_.
uint8 source
uint8 previous_source
uint32 episode_id
int64 effective_step
int64 requested_step
bool late
string<=64 requested_by
