"""
Run our controller against a ros2_control stack instead of the simulated plant.

    ros2 launch puma_fuzzy_ctc puma560_hardware.launch.py mode:=lyapunov

Starts, in the launch argument ``namespace`` (default none), the controller manager
(``ros2_control_node``) with the controllers of
share/puma_fuzzy_ctc/config/ros2_controllers.yaml, robot_state_publisher with the robot
description share/puma_fuzzy_ctc/urdf/puma560.urdf (it publishes ``robot_description``,
which the Jazzy controller manager waits for and builds its hardware from, and turns
``joint_states`` into ``/tf``), spawners that load and activate ``joint_state_broadcaster``
and ``effort_controller``, and our ``controller``, ``reference`` and ``recorder`` with the
hardware profile config/puma560_hardware.yaml: the controller starts inactive (configured,
no command) until a person activates it (``ros2 lifecycle set /controller activate``), the
reference is an approach from the arm's first measured pose to the
scenario's target, and the controller's threads run below the controller manager's
priority (the profile says why). The URDF's ``<ros2_control>`` block names the hardware
plugin (``mock_components/GenericSystem``: commands are mirrored as states, nothing
moves); for the real arm give a URDF naming the driver's plugin with
``description_file:=...`` (``scripts/make_urdf.py --hardware``; docs/ros.md, "Swapping
the simulator for ros2_control"). ``use_sim_time:=true`` when a simulator behind
ros2_control publishes ``/clock``. No ``plant`` is started.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, GroupAction
from launch.conditions import IfCondition
from launch.substitutions import Command, LaunchConfiguration, PathJoinSubstitution
from launch_ros.actions import Node, PushROSNamespace
from launch_ros.parameter_descriptions import ParameterValue
from launch_ros.substitutions import FindPackageShare

PACKAGE = 'puma_fuzzy_ctc'
PARAMS_FILE = 'puma560_hardware.yaml'
CONTROLLERS_FILE = 'ros2_controllers.yaml'
DESCRIPTION_FILE = 'puma560.urdf'
BROADCASTER = 'joint_state_broadcaster'
EFFORT_CONTROLLER = 'effort_controller'


def _share(*parts):
    return PathJoinSubstitution([FindPackageShare(PACKAGE), *parts])


def generate_launch_description():
    """Return the controller manager, spawners, robot_state_publisher and our nodes."""
    params = LaunchConfiguration('params_file')
    description = ParameterValue(Command(['cat ', LaunchConfiguration('description_file')]),
                                 value_type=str)
    bag = ParameterValue(LaunchConfiguration('bag'), value_type=str)
    effort = LaunchConfiguration('effort_controller')
    sim_time = {'use_sim_time': ParameterValue(LaunchConfiguration('use_sim_time'),
                                               value_type=bool)}
    return LaunchDescription([
        DeclareLaunchArgument('mode', default_value='lyapunov',
                              choices=['pd', 'flc', 'lyapunov'],
                              description='controller mode'),
        DeclareLaunchArgument('description_file',
                              default_value=_share('urdf', DESCRIPTION_FILE),
                              description='URDF with the <ros2_control> block of the hardware'),
        DeclareLaunchArgument('controllers_file',
                              default_value=_share('config', CONTROLLERS_FILE),
                              description='ros2_control controllers YAML'),
        DeclareLaunchArgument('params_file', default_value=_share('config', PARAMS_FILE),
                              description='ROS params file of our nodes (the hardware '
                                          'profile)'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of every node and relative topic '
                                          '(two arms: arm1, arm2)'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              choices=['true', 'false'],
                              description='follow /clock (a simulator behind ros2_control)'),
        DeclareLaunchArgument('effort_controller', default_value=EFFORT_CONTROLLER,
                              description='name of the effort controller to spawn and '
                                          'command (the UR driver: forward_effort_controller)'),
        DeclareLaunchArgument('bag', default_value='',
                              description='recorder output directory (must not exist)'),
        DeclareLaunchArgument('record', default_value='true', choices=['true', 'false'],
                              description='start the recorder'),
        GroupAction([PushROSNamespace(LaunchConfiguration('namespace')), *_nodes(
            params, description, bag, effort, sim_time)]),
    ])


def _nodes(params, description, bag, effort, sim_time):
    """Return the nodes, each given ``use_sim_time``; relative names follow the namespace."""
    return [
        # Since controller_manager 4.6 (Jazzy) the manager subscribes to the relative
        # robot_description topic itself (transient local): no remap is needed.
        Node(package='controller_manager', executable='ros2_control_node',
             name='controller_manager', output='screen',
             parameters=[LaunchConfiguration('controllers_file'), sim_time]),
        Node(package='robot_state_publisher', executable='robot_state_publisher',
             name='robot_state_publisher', output='screen',
             parameters=[{'robot_description': description}, sim_time]),
        Node(package='controller_manager', executable='spawner', name='spawner_' + BROADCASTER,
             output='screen',
             arguments=[BROADCASTER, '--controller-manager', 'controller_manager'],
             parameters=[sim_time]),
        Node(package='controller_manager', executable='spawner',
             name='spawner_' + EFFORT_CONTROLLER, output='screen',
             arguments=[effort, '--controller-manager', 'controller_manager'],
             parameters=[sim_time]),
        Node(package=PACKAGE, executable='controller', name='controller', output='screen',
             parameters=[params, {'mode': LaunchConfiguration('mode'),
                                  'effort_controller': effort}, sim_time]),
        Node(package=PACKAGE, executable='reference', name='reference', output='screen',
             parameters=[params, sim_time]),
        Node(package=PACKAGE, executable='recorder', name='recorder', output='screen',
             parameters=[params, {'output': bag}, sim_time],
             condition=IfCondition(LaunchConfiguration('record'))),
    ]
