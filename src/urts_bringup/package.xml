<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>urts_bringup</name>
  <version>0.1.0</version>
  <description>The URTS launcher: validates a scenario and starts every node as its own process.</description>
  <maintainer email="maintainers@urts.dev">URTS maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>urts_common</exec_depend>
  <exec_depend>urts_planning</exec_depend>
  <exec_depend>urts_behavior</exec_depend>
  <exec_depend>urts_motion</exec_depend>
  <exec_depend>urts_control</exec_depend>
  <exec_depend>urts_sim_bridge</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- the recorder's mcap and mcap-ros2-support come from pip (requirements.lock): no rosdep key -->
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
