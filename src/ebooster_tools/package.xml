<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ebooster_tools</name>
  <version>0.1.0</version>
  <description>Recorder, command player and bag analysis of the ebooster graph.</description>
  <maintainer email="maintainers@ebooster.dev">ebooster maintainers</maintainer>
  <license>Apache-2.0</license>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ebooster_msgs</exec_depend>
  <exec_depend>ebooster_common</exec_depend>
  <exec_depend>ebooster_plant</exec_depend>
  <exec_depend>ebooster_control</exec_depend>
  <exec_depend>acc_planner</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>type_description_interfaces</exec_depend>
  <!-- The recorder, replay and the visitor import the graph's message types by topic type. -->
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-lz4</exec_depend>
  <!-- PyPI only (rosdep's pip keys): rosbags, and zstd before Python 3.14's compression.zstd -->
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <!-- campaigns: Dask distributed and Parquet -->
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
