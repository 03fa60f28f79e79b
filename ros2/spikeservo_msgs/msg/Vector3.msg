# From idl/spikeservo/msg/Geometry.idl (ros2/spikeservo_msgs/msgs_from_idl.py): units, frames
# and signs are in the IDL's comments. The wire type is spikeservo::msg::dds_::Vector3_.
float64 x
float64 y
float64 z
