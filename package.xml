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

  <!-- ROS packages the nodes import (test/packaging/test_package_xml.py checks the list
       against the imports) -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>lifecycle_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>trajectory_msgs</exec_depend>
  <!-- the launch files -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <!-- nodes and plugins launch/puma560_hardware.launch.py starts (the hardware swap):
       ros2_control_node and spawner, robot_state_publisher, the two controllers, and
       mock_components/GenericSystem, which hardware_interface provides -->
  <exec_depend>controller_manager</exec_depend>
  <exec_depend>robot_state_publisher</exec_depend>
  <exec_depend>joint_state_broadcaster</exec_depend>
  <exec_depend>effort_controllers</exec_depend>
  <exec_depend>hardware_interface</exec_depend>

  <!-- Python packages (rosdep keys of ros/rosdistro's rosdep/python.yaml; rosbags has
       only the pip key python3-rosbags-pip). zstandard and lz4 are imported only to read
       MCAP chunks compressed that way (bags/mcap_scan.py; the recorder writes none).
       mujoco is imported only for the MuJoCo plant engine (simulation/mujoco_engine.py,
       engine: mujoco); requirements-core.txt installs it with pip. foxglove (the Foxglove
       SDK) is imported only by the live view (nodes/foxglove_view.py), and websockets only
       by the live view's benchmark client (benchmarks/viewer_client.py);
       requirements-core.txt installs both with pip. dask's distributed is imported only
       for studies on a cluster (evaluation/cluster.py, with the scheduler or workers options); pip
       installs it from requirements-core.txt. -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-numba</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>

  <!-- Tests. scikit-fuzzy (an independent fuzzy oracle) and mcap-ros2-support (an
       independent MCAP reader) have no rosdep key: requirements-test.txt installs them
       with pip; pinocchio is the ROS package of the same name (pip: pin). -->
  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-pytest-timeout</test_depend>
  <test_depend>python3-flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>pinocchio</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
