# From idl/spikeservo/msg/NodeStatus.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::EndpointStatus_.
string<=96 topic
bool is_writer
uint32 matched
string<=24[<=16] matched_participants
