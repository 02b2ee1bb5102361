<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>iivs_ros2_control</name>
  <version>0.1.0</version>
  <description>A ros2_control controller plugin running the iivs I&amp;I adaptive visual servo (the paper's cascade, torques on two joints) through the iivs C ABI. A skeleton: not built or run with ROS 2 by the iivs project (see README.md).</description>
  <maintainer email="iivs@example.invalid">iivs</maintainer>
  <license>MIT OR Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>

  <depend>controller_interface</depend>
  <depend>hardware_interface</depend>
  <depend>pluginlib</depend>
  <depend>rclcpp</depend>
  <depend>rclcpp_lifecycle</depend>
  <depend>geometry_msgs</depend>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
