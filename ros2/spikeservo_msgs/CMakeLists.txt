# A ROS 2 interface package, built in a ROS 2 workspace (colcon), not by this project's build.
# Its messages are written from idl/ by msgs_from_idl.py and checked against it by
# test/msgs_match_idl_test.py (ctest ros2_msgs_test). Not built against a ROS 2 installation here:
# ROS 2 is not a Debian 12 package.
cmake_minimum_required(VERSION 3.8)
project(spikeservo)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  msg/Vector3.msg
  msg/Quaternion.msg
  msg/Command.msg
  msg/State.msg
  msg/Features.msg
  msg/SnnTelemetry.msg
  msg/EpisodeRequest.msg
  msg/EpisodeStatus.msg
  msg/SourceSelect.msg
  msg/SourceSwitch.msg
  msg/CameraImage.msg
  msg/SnnWeights.msg
  msg/EndpointStatus.msg
  msg/NodeStatus.msg
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
