# ros2_control controllers for the hardware swap (launch/puma560_hardware.launch.py; docs/ros.md,
# "Swapping the simulator for ros2_control"). The hardware itself is the <ros2_control> block
# of urdf/puma560.urdf (mock_components/GenericSystem unless a driver's plugin is put there:
# scripts/make_urdf.py --hardware).
controller_manager:
  ros__parameters:
    update_rate: 1000          # Hz
    # Clamp every command to the URDF's limits (the effort interfaces' min/max, the joints'
    # <limit effort>) before it reaches the hardware. The Jazzy default is false: the
    # manager then logs "Command limits from URDF will be ignored" and a wrong torque goes
    # through unclamped (our controller clamps too, but nothing else in the stack would).
    enforce_command_limits: true
    joint_state_broadcaster:
      type: joint_state_broadcaster/JointStateBroadcaster
    effort_controller:
      type: effort_controllers/JointGroupEffortController

# Publishes joint_states (relative: it follows the controller manager's namespace) for the
# joints of the <ros2_control> block, effort included: without the effort state interface
# (the URDF declares one) the broadcaster would publish NaN effort and a bag of the run
# would have no torque figures.
joint_state_broadcaster:
  ros__parameters:
    joints: [joint_1, joint_2, joint_3]
    interfaces: [position, velocity, effort]

# Forwards effort_controller/commands (std_msgs/Float64MultiArray, this joint order) to the
# effort command interfaces. No command timeout: the last command stays applied until a new
# one comes or the controller is deactivated (then it writes 0 effort). See docs/ros.md.
effort_controller:
  ros__parameters:
    joints: [joint_1, joint_2, joint_3]
