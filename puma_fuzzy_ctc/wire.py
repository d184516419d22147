"""
The wire contract of a run: topic names, message types, joint names, labels, status names.

Every module that publishes, subscribes, records or reads a run takes these names from here,
so the plant, the controller, the recorder, the bag reader and the tests agree by
construction. Nothing here imports numba or rclpy: the bag reader uses it on machines
without ROS.

The topics are ros2_control's where ros2_control has one (``joint_states`` from the
joint_state_broadcaster, ``effort_controller/commands`` into a JointGroupEffortController
named ``effort_controller``), so a real arm's driver stack can replace the plant. The loop's
names are *relative*, as ros2_control's are: they resolve in the node's namespace, so
``--ros-args -r __ns:=/arm1`` (or a launcher namespace) moves a whole graph to
``/arm1/joint_states``, ``/arm1/effort_controller/commands``, ... In the root namespace
they are the familiar ``/joint_states`` etc. ``/diagnostics`` and ``/clock`` are absolute,
as ``diagnostic_updater`` and rclpy's time source have them.
"""

__all__ = ['DEFAULT_JOINTS', 'DEFAULT_EFFORT_CONTROLLER', 'UR_EFFORT_CONTROLLER',
           'STATE_TOPIC', 'COMMAND_TOPIC', 'TRAJECTORY_TOPIC', 'DIAGNOSTICS_TOPIC',
           'ROBOT_DESCRIPTION_TOPIC', 'ROBOT_DESCRIPTION_TYPE', 'CONTROLLER_STATE_PREFIX',
           'TF_TOPIC', 'TF_STATIC_TOPIC', 'TF_TYPE',
           'CONTROLLER_STATE_PARTS', 'CONTROLLER_STATE_TOPICS',
           'CLOCK_TOPIC', 'ROSOUT_TOPIC', 'PARAMETER_EVENTS_TOPIC', 'STATE_TYPE',
           'COMMAND_TYPE', 'TRAJECTORY_TYPE', 'DIAGNOSTICS_TYPE', 'TOPIC_TYPES',
           'TRANSIENT_LOCAL_TOPICS', 'DISPLAY_TOPICS', 'DISPLAY_RATE_HZ', 'PROGRESS_TOPIC',
           'PROGRESS_TYPE', 'PLANT_STATUS',
           'CONTROLLER_STATUS', 'RECORDER_STATUS',
           'RECORDER_STATS_KEY', 'STAMP_TAG_PREFIX', 'command_topic', 'status_name', 'resolve',
           'stamp_tag', 'parse_stamp_tag']

#: Joint names of the arm, in the order of commands (the ``joints`` parameter's default).
DEFAULT_JOINTS = ('joint_1', 'joint_2', 'joint_3')

#: Name of the effort controller whose ``~/commands`` our controller writes (the
#: ``effort_controller`` parameter of controller and plant). The UR driver names its
#: ``forward_effort_controller``.
DEFAULT_EFFORT_CONTROLLER = 'effort_controller'
UR_EFFORT_CONTROLLER = 'forward_effort_controller'


def command_topic(controller=DEFAULT_EFFORT_CONTROLLER):
    """Return the (relative) command topic of the effort controller ``controller``."""
    return f'{controller}/commands'


STATE_TOPIC = 'joint_states'
COMMAND_TOPIC = command_topic()
TRAJECTORY_TOPIC = 'reference/trajectory'
DIAGNOSTICS_TOPIC = '/diagnostics'
#: The URDF (std_msgs/String, reliable, transient local), as robot_state_publisher has it;
#: the Jazzy controller manager waits for it. The plant publishes it in simulation.
ROBOT_DESCRIPTION_TOPIC = 'robot_description'
#: The controller's live state stream (JTC's ``~/controller_state``, as three JointState
#: topics): ``~/controller_state/<part>`` of the node, i.e. these names relative to the
#: namespace for the default node name ``controller`` (what the recorder subscribes to).
CONTROLLER_STATE_PREFIX = 'controller_state'
CONTROLLER_STATE_PARTS = ('reference', 'error', 'output')
CONTROLLER_STATE_TOPICS = tuple(f'controller/{CONTROLLER_STATE_PREFIX}/{p}'
                                for p in CONTROLLER_STATE_PARTS)
CLOCK_TOPIC = '/clock'
ROSOUT_TOPIC = '/rosout'
PARAMETER_EVENTS_TOPIC = '/parameter_events'

STATE_TYPE = 'sensor_msgs/msg/JointState'
COMMAND_TYPE = 'std_msgs/msg/Float64MultiArray'
TRAJECTORY_TYPE = 'trajectory_msgs/msg/JointTrajectory'
DIAGNOSTICS_TYPE = 'diagnostic_msgs/msg/DiagnosticArray'
ROBOT_DESCRIPTION_TYPE = 'std_msgs/msg/String'
#: The links' transforms, as robot_state_publisher publishes them (absolute names, as tf2_ros
#: has them): moving joints on /tf, fixed ones once on /tf_static (transient local). The
#: recorder writes them into the bag from the states; the live view publishes them.
TF_TOPIC = '/tf'
TF_STATIC_TOPIC = '/tf_static'
TF_TYPE = 'tf2_msgs/msg/TFMessage'

#: Topics of a run with their message types (the recorder's default ``topics``).
TOPIC_TYPES = {
    STATE_TOPIC: STATE_TYPE,
    COMMAND_TOPIC: COMMAND_TYPE,
    TRAJECTORY_TOPIC: TRAJECTORY_TYPE,
    DIAGNOSTICS_TOPIC: DIAGNOSTICS_TYPE,
    ROBOT_DESCRIPTION_TOPIC: ROBOT_DESCRIPTION_TYPE,
    **{t: STATE_TYPE for t in CONTROLLER_STATE_TOPICS},
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
    PARAMETER_EVENTS_TOPIC: 'rcl_interfaces/msg/ParameterEvent',
    ROSOUT_TOPIC: 'rcl_interfaces/msg/Log',
}
#: Topics whose publishers are transient local (latched): the recorder subscribes likewise.
TRANSIENT_LOCAL_TOPICS = (TRAJECTORY_TOPIC, ROBOT_DESCRIPTION_TOPIC, ROSOUT_TOPIC)
#: The recorder's display-rate copies of the loop's 1 kHz streams (nodes/display_relay.py),
#: which the live view reads instead of the streams themselves, and their rate.
DISPLAY_TOPICS = {STATE_TOPIC: f'display/{STATE_TOPIC}', COMMAND_TOPIC: f'display/{COMMAND_TOPIC}'}
DISPLAY_RATE_HZ = 50.0
#: Lockstep: the stamp up to which the recorder has written the states, commands and /clock
#: (``builtin_interfaces/Time``), which a lockstep plant waits for (docs/bags.md, Pacing).
PROGRESS_TOPIC = 'recorder/progress'
PROGRESS_TYPE = 'builtin_interfaces/msg/Time'


def status_name(node, task):
    """Return a diagnostic status name as diagnostic_updater writes it: ``"<node>: <task>"``."""
    return f'{node}: {task}'


#: Names of our nodes' diagnostic statuses on ``/diagnostics`` (default node names).
PLANT_STATUS = status_name('plant', 'timing')
CONTROLLER_STATUS = status_name('controller', 'timing')
RECORDER_STATUS = status_name('recorder', 'recording')

#: Key of the recorder's statistics (JSON) in the bag's ``custom_data``.
RECORDER_STATS_KEY = 'puma_fuzzy_ctc.recorder'

#: Prefix of the label of the command's first layout dimension that names the JointState
#: stamp (ns) the command was computed from. ros2_control's effort controller ignores the
#: layout; our plant uses it to pair a command with its state (lockstep, freshness figures).
STAMP_TAG_PREFIX = 'state_stamp_ns='


def resolve(name, namespace='/'):
    """Return the absolute name of topic ``name`` for a node in ``namespace`` (no ``~``)."""
    if name.startswith('/'):
        return name
    return namespace.rstrip('/') + '/' + name


def stamp_tag(stamp_ns):
    """Return the layout label a command carries for the state stamped ``stamp_ns`` (ns)."""
    return STAMP_TAG_PREFIX + str(stamp_ns)


def parse_stamp_tag(label):
    """Return the stamp (int ns) named by a command's layout label, or None."""
    if label.startswith(STAMP_TAG_PREFIX):
        try:
            return int(label[len(STAMP_TAG_PREFIX):])
        except ValueError:
            return None
    return None
