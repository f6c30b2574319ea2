<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>geared_rotor_monitor</name>
  <version>0.1.0</version>
  <description>
    Finite-element rotordynamics of geared multi-shaft rotors and a ROS 2 node
    that watches shaft speed and mesh load and publishes modal frequencies,
    critical-speed margins, alerts and /diagnostics live.
  </description>
  <maintainer email="maintainers@example.org">geared_rotor_monitor maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- The node is pure Rust (ros2-client over RustDDS) and builds with
       colcon-cargo (ament_cargo). Its own messages (msg/*.msg, ROS package
       name geared_rotor_monitor) are mirrored as serde structs; an ament_cargo
       package cannot run rosidl generators, so C++/Python users of these
       types need the .msg files built by an interface package - see
       docs/decisions/ros-0002-package-and-interfaces.md. The depends below
       are the standard interface packages whose types the node speaks. -->

  <depend>builtin_interfaces</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>diagnostic_msgs</depend>

  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>

  <export>
    <build_type>ament_cargo</build_type>
  </export>
</package>
