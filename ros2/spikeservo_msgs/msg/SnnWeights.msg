# From idl/spikeservo/msg/SnnWeights.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::SnnWeights_.
uint8 FORMAT_SAFETENSORS=1

uint32 version
uint8 format
uint32 crc32
uint32 episodes_trained
string<=256 note
uint8[] blob
