<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>puma_fuzzy_ctc</name>
  <version>0.1.0</version>
  <description>
    Fuzzy-logic computed-torque control of the first three joints of a PUMA-560:
    PD-CTC, FLCTC and Lyapunov FLCTC controllers, a 1 kHz plant simulator, step and
    ramp references, an MCAP recorder, analysis and prisoner's-dilemma gain tuning.
  </description>
  <maintainer email="maintainers@puma-fuzzy-ctc.invalid">puma_fuzzy_ctc maintainers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_python</buildtool_depend>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-mcap-pip</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-skfuzzy-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
