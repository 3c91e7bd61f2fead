<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>dcm_walking</name>
  <version>0.1.0</version>
  <description>
    ROS 2 walking controller for humanoids based on the Divergent Component of Motion (DCM):
    DCM planning (single support, continuous double support, heel-to-toe, 3-D), DCM tracking
    and contact-force distribution at a fixed rate, plus a mock CoM estimator. Written in Rust
    on ros2-client; defines its footstep plan, CoM state, setpoint and plan status messages.
  </description>
  <maintainer email="dcm_walking@example.com">dcm_walking maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
