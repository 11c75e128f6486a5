<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>acc_planner</name>
  <version>0.1.0</version>
  <description>Full-speed-range ACC planner with stop and go, and an emergency brake source.</description>
  <maintainer email="maintainers@ebooster.dev">ebooster maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ebooster_msgs</exec_depend>
  <exec_depend>ebooster_common</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
