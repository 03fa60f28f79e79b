<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <!-- The package is named "spikeservo", not "spikeservo_msgs": rosidl derives the DDS type name
       from it (spikeservo::msg::dds_::State_), and only that name matches the services'. -->
  <name>spikeservo</name>
  <version>0.1.0</version>
  <description>spikeservo's messages for ROS 2, wire-compatible with the project's idl/ (docs/interop.md).</description>
  <maintainer email="spikeservo@example.invalid">spikeservo</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
