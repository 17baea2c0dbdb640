<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>los_observer</name>
  <version>0.1.0</version>
  <description>Observer: local EKFs, cross-covariance, scalar-weighted fusion, n-step predictor, LOS guidance law and the offline simulator.</description>
  <maintainer email="maintainers@los-tracking.invalid">LOS tracking maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>los_interfaces_py</exec_depend>
  <exec_depend>los_target_sim</exec_depend>
  <exec_depend>los_robot_sim</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-filterpy-pip</exec_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
