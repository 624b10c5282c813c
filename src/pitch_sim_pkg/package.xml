<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>pitch_sim_pkg</name>
  <version>0.1.0</version>
  <description>Real-time pitch-dynamics simulator of a two-axle heavy truck (Cao, Rakheja and Su, "Heavy Vehicle Pitch Dynamics and Suspension Tuning, Part I"): a numpy/scipy physics core, thin rclpy nodes, a graph launcher, MCAP recording and the paper's study tools.</description>
  <maintainer email="pitch-sim@example.com">pitch_sim developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>pitch_msgs_pkg</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
