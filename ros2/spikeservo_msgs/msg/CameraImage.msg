# From idl/spikeservo/msg/CameraImage.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::CameraImage_.
uint32 episode_id
uint32 step
uint16 width
uint16 height
uint32 row_stride
string<=16 encoding
uint16 downsample
bool visible
float32[8] corners_px
uint8[] data
