"""
The URDF's ``<ros2_control>`` block: the hardware plugin, its parameters and the interfaces.

Every joint gets an ``effort`` command interface bounded by ``min``/``max`` from
`puma_fuzzy_ctc.model.limits` (the controller manager clamps commands to them when its
``enforce_command_limits`` is true, config/ros2_controllers.yaml; otherwise it logs that
they are ignored) and ``position``, ``velocity`` and ``effort`` state interfaces. Without an
effort state interface joint_state_broadcaster publishes NaN effort, and a bag of the run
has no torque figures; ``mock_components/GenericSystem`` mirrors each command into the
state interface of the same name, so its effort state is the commanded effort.

`Hardware` names the plugin and its ``<param>`` entries. `hardware_preset` gives the
stacks this package is known to stand behind (docs/ros.md, "Swapping the simulator for
ros2_control"); any other name is taken as a driver's plugin, with the parameters given.
"""

from dataclasses import dataclass, field

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.limits import TORQUE_LIMITS

__all__ = ['Hardware', 'HARDWARE_PRESETS', 'hardware_preset', 'parse_hardware_params',
           'ros2_control_lines', 'gazebo_lines']

#: Presets: ``name: (plugin, default parameters)``. ``mock`` is the stock test system;
#: ``topic_based`` is PickNik's topic_based_ros2_control (its defaults are
#: /robot_joint_commands and /robot_joint_states: named here so the topics are explicit);
#: ``gazebo`` is gz_ros2_control, which also needs the ``<gazebo>`` plugin tag
#: (`gazebo_lines`) naming the controllers YAML.
HARDWARE_PRESETS = {
    'mock': ('mock_components/GenericSystem', {}),
    'topic_based': ('topic_based_ros2_control/TopicBasedSystem',
                    {'joint_commands_topic': '/puma560/joint_commands',
                     'joint_states_topic': '/puma560/joint_states'}),
    'gazebo': ('gz_ros2_control/GazeboSimSystem', {}),
}


@dataclass(frozen=True)
class Hardware:
    """
    A ros2_control hardware plugin and its ``<param>`` entries.

    Attributes
    ----------
    plugin : str
        pluginlib name, e.g. ``mock_components/GenericSystem`` or a driver's.
    params : dict
        ``{name: value}`` written as ``<param name="name">value</param>`` in ``<hardware>``.
    gazebo_parameters : str
        For gz_ros2_control: the controllers YAML its Gazebo system plugin loads; empty for
        every other plugin (no ``<gazebo>`` tag is written).

    """

    plugin: str = HARDWARE_PRESETS['mock'][0]
    params: dict = field(default_factory=dict)
    gazebo_parameters: str = ''

    def __post_init__(self):
        """Refuse names that would break the XML or ros2_control's plugin lookup."""
        _check_text('hardware plugin', self.plugin)
        if '/' not in self.plugin:
            raise UserError(f'hardware plugin {self.plugin!r} must be a pluginlib name '
                            f'"package/Class" or one of {sorted(HARDWARE_PRESETS)}')
        for name, value in self.params.items():
            _check_text('hardware parameter name', name)
            _check_text(f'hardware parameter {name!r}', str(value), allow_empty=True)
        _check_text('gazebo parameters file', self.gazebo_parameters, allow_empty=True)


def _check_text(what, text, allow_empty=False):
    if not isinstance(text, str) or (not text and not allow_empty) or \
            any(c in text for c in '<>&"\n'):
        raise UserError(f'{what} must be plain text without <, >, &, " or newlines; '
                        f'got {text!r}')


def parse_hardware_params(items):
    """
    Return ``{name: value}`` from ``NAME=VALUE`` strings (the command line's ``--param``).

    Raises
    ------
    UserError
        An item has no ``=`` or an empty name, or a name is given twice.

    """
    out = {}
    for item in items:
        name, sep, value = item.partition('=')
        name = name.strip()
        if not sep or not name:
            raise UserError(f'hardware parameter {item!r} must be NAME=VALUE, e.g. '
                            f'joint_states_topic=/arm/joint_states')
        if name in out:
            raise UserError(f'hardware parameter {name!r} is given twice')
        out[name] = value.strip()
    return out


def hardware_preset(name, params=None, gazebo_parameters=''):
    """
    Return the `Hardware` of preset ``name`` or of the driver plugin ``name``.

    ``params`` override or extend the preset's parameters. ``gazebo_parameters`` is used
    by the ``gazebo`` preset only, and needed there: gz_ros2_control reads the controllers
    YAML from that absolute path (the installed config/ros2_controllers.yaml, say).

    Raises
    ------
    UserError
        ``gazebo`` without an absolute ``gazebo_parameters``, or a bad name (`Hardware`).

    """
    plugin, defaults = HARDWARE_PRESETS.get(name, (name, {}))
    merged = {**defaults, **(params or {})}
    gz = ''
    if name == 'gazebo':
        if not gazebo_parameters.startswith('/'):
            raise UserError('the gazebo hardware needs the absolute path of its controllers '
                            'YAML (--gz-parameters /path/to/ros2_controllers.yaml); got '
                            f'{gazebo_parameters!r}')
        gz = gazebo_parameters
    return Hardware(plugin, merged, gz)


def ros2_control_lines(system_name, joints, hardware):
    """Return the ``<ros2_control>`` element's lines for ``joints``, limits from the model."""
    # no "--" in an XML comment: it is not well-formed
    lines = [f'  <ros2_control name="{system_name}" type="system">',
             '    <!-- The hardware plugin (choose it with scripts/make_urdf.py): the mock,',
             '         mock_components/GenericSystem, mirrors each command into the state',
             '         of the same name (tests, dry runs; nothing moves). Effort commands',
             '         are bounded by min/max, enforced when the controller manager has',
             '         enforce_command_limits: true. See docs/ros.md. -->',
             '    <hardware>',
             f'      <plugin>{hardware.plugin}</plugin>']
    lines += [f'      <param name="{k}">{v}</param>' for k, v in sorted(hardware.params.items())]
    lines.append('    </hardware>')
    for name, limit in zip(joints, TORQUE_LIMITS):
        lines += [f'    <joint name="{name}">',
                  '      <command_interface name="effort">',
                  f'        <param name="min">{-float(limit)!r}</param>',
                  f'        <param name="max">{float(limit)!r}</param>',
                  '      </command_interface>']
        for state in ('position', 'velocity', 'effort'):
            lines += [f'      <state_interface name="{state}">',
                      '        <param name="initial_value">0.0</param>',
                      '      </state_interface>']
        lines.append('    </joint>')
    lines.append('  </ros2_control>')
    return lines


def gazebo_lines(hardware):
    """Return the ``<gazebo>`` tag that loads gz_ros2_control's system plugin, or no lines."""
    if not hardware.gazebo_parameters:
        return []
    return ['  <gazebo>',
            '    <plugin filename="gz_ros2_control-system"',
            '            name="gz_ros2_control::GazeboSimROS2ControlPlugin">',
            f'      <parameters>{hardware.gazebo_parameters}</parameters>',
            '    </plugin>',
            '  </gazebo>']
