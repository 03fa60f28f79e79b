# From idl/spikeservo/msg/NodeStatus.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::NodeStatus_.
# The IDL keys this type by `node`; .msg cannot, so a ROS 2 endpoint of this type does not
# match the services' (docs/interop.md).
uint8 STATE_STARTING=0
uint8 STATE_IDLE=1
uint8 STATE_RUNNING=2
uint8 STATE_STOPPING=3
uint32 MAX_ENDPOINTS=16
uint32 MAX_MATCHED_PARTICIPANTS=16

string<=64 node
uint32 pid
string<=64 host
string<=24 participant
uint8 state
uint32 episode_id
uint32 step
float64 uptime_s
string<=256 detail
EndpointStatus[<=16] endpoints
