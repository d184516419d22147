"""
Parameter schema of the ROS nodes: one frozen dataclass per node, with ``validate()``.

The schema lives in the core (no rclpy here). Each config class lists its ROS parameters as
`ParamSpec` entries (name, default, description, allowed values or range, read-only); the
nodes declare their ROS parameters from that list with descriptors, and build a validated
config with ``from_parameters``. The CLI and ``config/puma_fuzzy_ctc.yaml`` use the same
names, so one schema describes every place a value can come from.

A bad value raises `ValueError` naming the parameter and what it accepts; nodes turn that
into a refused ``set_parameters`` (with the reason) at runtime or a one-line error at
start-up.
"""

from dataclasses import dataclass
from typing import ClassVar

from puma_fuzzy_ctc.control.laws import MODES, TORQUE_LIMITS, Gains, default_gains
from puma_fuzzy_ctc.control.reference import Scenario, load_scenario
from puma_fuzzy_ctc.control.rules import load_rule_table
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.graph.gain_params import gain_specs, gains_file_gains
from puma_fuzzy_ctc.graph.param_spec import ParamSpec, SchemaConfig, check_joints, check_ros_name
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS
from puma_fuzzy_ctc.simulation.drive import DEFAULT_SUBSTEPS, HOLD_KD, HOLD_KP
from puma_fuzzy_ctc.simulation.stepper import ENGINES
from puma_fuzzy_ctc.wire import DEFAULT_EFFORT_CONTROLLER, DEFAULT_JOINTS, UR_EFFORT_CONTROLLER

__all__ = ['ParamSpec', 'PlantConfig', 'ControllerConfig', 'ReferenceConfig', 'CLOCKS',
           'EXECUTORS', 'POSITION_LIMITS']

CLOCKS = ('realtime', 'lockstep')
EXECUTORS = ('events', 'single_threaded')

_JOINTS = ParamSpec('joints', DEFAULT_JOINTS, 'joint names, in the order of the command '
                    'array', length=3, read_only=True)
_EFFORT_CONTROLLER = ParamSpec(
    'effort_controller', DEFAULT_EFFORT_CONTROLLER, 'name of the effort controller whose '
    '<name>/commands carry the torques (ros2_control JointGroupEffortController; the UR '
    f'driver calls it {UR_EFFORT_CONTROLLER})', read_only=True)
#: With autostart false: configure at start and stay inactive (the controller spawner's
#: ``--inactive``), so that one ``activate`` by a person starts the node (hardware profile).
_CONFIGURE_AT_START = ParamSpec(
    'configure_at_start', False, 'with autostart false: configure at start and stay '
    'inactive until the activate transition (ros2 lifecycle set <node> activate); false: '
    'stay unconfigured; ignored with autostart true', read_only=True)
#: Realtime options as ros2_control_node names them (applied at configure; nodes/realtime.py).
_REALTIME = (
    ParamSpec('thread_priority', 50, 'SCHED_FIFO priority of the loop, as ros2_control_node\'s '
              '(0: normal scheduling); without permission one warning naming the fix, then '
              'normal scheduling', low=0, high=99, read_only=True),
    ParamSpec('lock_memory', False, 'lock the process\'s memory (mlockall); a warning if '
              'refused', read_only=True),
    ParamSpec('cpu_affinity', (), 'CPUs to run on (an integer or a list; empty: any)',
              low=0, high=4095, read_only=True, element='int'),
    ParamSpec('realtime_scope', 'process', 'threads that get thread_priority and '
              'cpu_affinity: process (every thread, the DDS threads included) or thread (the '
              'executor\'s)', choices=('process', 'thread'), read_only=True),
)
_EXECUTOR = ParamSpec('executor', 'events', 'rclpy executor: events (EventsExecutor, lower '
                      'latency on 2 cores) or single_threaded', choices=EXECUTORS,
                      read_only=True)


@dataclass(frozen=True)
class PlantConfig(SchemaConfig):
    """
    Parameters of the ``plant`` node (the simulated PUMA-560 and its driver).

    The safe reaction (drive semantics) and the forward semantics: nodes/plant.py.
    """

    joints: tuple = DEFAULT_JOINTS
    clock: str = 'realtime'
    rate_hz: float = 1000.0
    substeps: int = DEFAULT_SUBSTEPS
    engine: str = 'closed_form'
    parameter_set: str = 'armstrong1986'
    uncertainty_seed: int = -1
    initial_position: tuple = (0.0, 0.0, 0.0)
    initial_velocity: tuple = (0.0, 0.0, 0.0)
    command_timeout: float = 0.02
    lockstep_timeout: float = 1.0
    lockstep_pace_lead: int = 60
    lockstep_pace_timeout: float = 2.0
    command_semantics: str = 'drive'
    pause_states: bool = False
    torque_limits: tuple = TORQUE_LIMITS
    position_lower_limits: tuple = tuple(lo for lo, _ in POSITION_LIMITS)
    position_upper_limits: tuple = tuple(hi for _, hi in POSITION_LIMITS)
    hold_kp: tuple = HOLD_KP
    hold_kd: tuple = HOLD_KD
    duration: float = 0.0
    autostart: bool = True
    configure_at_start: bool = False
    start_min_subscribers: int = 1
    diagnostics_rate_hz: float = 10.0
    probe_topic: str = ''
    description_file: str = ''
    effort_controller: str = DEFAULT_EFFORT_CONTROLLER
    thread_priority: int = 50
    lock_memory: bool = False
    cpu_affinity: tuple = ()
    realtime_scope: str = 'process'
    executor: str = 'events'

    PARAMETERS: ClassVar[tuple] = (
        _JOINTS,
        ParamSpec('clock', 'realtime', 'realtime: own 1 kHz wall timer, zero-order hold of '
                  'the latest command; lockstep: publish /clock and advance one step per '
                  'command', choices=CLOCKS, read_only=True),
        ParamSpec('rate_hz', 1000.0, 'tick rate, Hz (tick length 1/rate_hz)', low=1.0,
                  high=10000.0, read_only=True),
        ParamSpec('substeps', DEFAULT_SUBSTEPS, 'RK4 steps per tick (the offline '
                  'simulation\'s default too; docs/drive.md)', low=1, high=64, read_only=True),
        ParamSpec('engine', 'closed_form', 'what integrates the arm behind the drive: '
                  'closed_form (the compiled model the controller inverts) or mujoco (MuJoCo '
                  'compiled from urdf/puma560.urdf at configure; pip install mujoco)',
                  choices=ENGINES, read_only=True),
        ParamSpec('parameter_set', 'armstrong1986', 'plant constants: a set name in config/ '
                  'or a YAML path', read_only=True),
        ParamSpec('uncertainty_seed', -1, 'seed of the draw within the set\'s ranges; -1: '
                  'nominal values', low=-1, high=2**31 - 1, read_only=True),
        ParamSpec('initial_position', (0.0, 0.0, 0.0), 'start pose, rad', length=3,
                  low=-10.0, high=10.0, read_only=True),
        ParamSpec('initial_velocity', (0.0, 0.0, 0.0), 'start velocity, rad/s', length=3,
                  low=-100.0, high=100.0, read_only=True),
        ParamSpec('command_timeout', 0.02, 'realtime: a command older than this (s) is '
                  'replaced by the safe reaction (brake and hold)', low=1e-4, high=10.0),
        ParamSpec('lockstep_timeout', 1.0, 'lockstep: wall time (s) to wait for the command '
                  'of the last state before stepping with the safe reaction', low=1e-3,
                  high=60.0),
        ParamSpec('lockstep_pace_lead', 60, 'lockstep: steps the plant may run ahead of the '
                  'recorder\'s progress (recorder/progress) before it waits, fewer than the '
                  'writers keep (100) and more than the recorder\'s progress_every (20); '
                  '0: never waits', low=0, high=90),
        ParamSpec('lockstep_pace_timeout', 2.0, 'lockstep: wall time (s) to wait for the '
                  'recorder before stepping anyway (counted as pace_timeouts)', low=1e-3,
                  high=60.0),
        ParamSpec('command_semantics', 'drive', 'drive: the safe reaction; forward: ros2_control'
                  '\'s effort controller (docs/ros.md)', choices=('drive', 'forward'),
                  read_only=True),
        ParamSpec('pause_states', False, 'test hook: no joint_states while the arm moves'),
        ParamSpec('torque_limits', tuple(TORQUE_LIMITS), 'the drive\'s torque limits, N m: '
                  'any command (or hold) beyond them is clamped, counted as clamped_commands',
                  length=3, low=1e-6, high=1e4),
        ParamSpec('position_lower_limits', tuple(lo for lo, _ in POSITION_LIMITS),
                  'hard stops, rad (lower): at a stop the joint stays at the stop and its '
                  'velocity into the stop is zeroed', length=3, low=-10.0, high=10.0,
                  read_only=True),
        ParamSpec('position_upper_limits', tuple(hi for _, hi in POSITION_LIMITS),
                  'hard stops, rad (upper)', length=3, low=-10.0, high=10.0,
                  read_only=True),
        ParamSpec('hold_kp', HOLD_KP, 'safe reaction (command loss): stiffness of the PD '
                  'hold about the pose latched at its onset, N m/rad, on top of gravity '
                  'compensation; torques clamped to torque_limits (docs/drive.md)', length=3,
                  low=0.0, high=1e5),
        ParamSpec('hold_kd', HOLD_KD, 'safe reaction: velocity damping of the hold, '
                  'N m s/rad', length=3, low=0.0, high=1e4),
        ParamSpec('duration', 0.0, 'simulated seconds after which the plant stops stepping '
                  'and publishing (0: run until stopped)', low=0.0, high=1e6, read_only=True),
        ParamSpec('autostart', True, 'configure at start, activate as soon as the start '
                  'condition holds; false: stay unconfigured until the lifecycle '
                  'transitions come (the launcher drives them)', read_only=True),
        _CONFIGURE_AT_START,
        ParamSpec('start_min_subscribers', 1, 'start condition: /joint_states has this many '
                  'matched subscriptions (the launcher: controller + recorder) and, in '
                  'lockstep, the commands have a publisher', low=0, high=100,
                  read_only=True),
        ParamSpec('diagnostics_rate_hz', 10.0, 'rate of the plant\'s /diagnostics, Hz', low=0.1,
                  high=100.0, read_only=True),
        ParamSpec('probe_topic', '', 'benchmark only: a Float64MultiArray topic whose '
                  'stamp-tagged replies are timed like commands but never applied',
                  read_only=True),
        ParamSpec('description_file', '', 'URDF published on robot_description (reliable, '
                  'transient local), as robot_state_publisher would; empty: the package\'s '
                  'urdf/puma560.urdf; none: publish nothing', read_only=True),
        _EFFORT_CONTROLLER,
        *_REALTIME,
        _EXECUTOR,
    )

    @property
    def dt(self):
        """Tick length, s."""
        return 1.0 / self.rate_hz

    def _validate_more(self):
        check_joints(self.joints)
        check_ros_name(self.effort_controller)
        self.check_needs('command_semantics', 'forward', 'clock', 'realtime')  # ros2_control
        if self.command_timeout < self.dt:
            raise UserError(f'parameter \'command_timeout\' must be at least one tick '
                            f'(1/rate_hz = {self.dt:g} s); got {self.command_timeout!r}')
        lo, hi, q0 = self.position_lower_limits, self.position_upper_limits, \
            self.initial_position
        for j in range(3):
            if not lo[j] < hi[j]:
                raise UserError(f'parameter \'position_lower_limits\' must be below '
                                f'\'position_upper_limits\' for every joint; joint {j + 1}: '
                                f'{lo[j]} >= {hi[j]}')
            if not lo[j] <= q0[j] <= hi[j]:
                raise UserError(f'parameter \'initial_position\' is outside the joint '
                                f'limits for joint {j + 1}: {q0[j]} not in '
                                f'[{lo[j]}, {hi[j]}]')


@dataclass(frozen=True)
class ControllerConfig(SchemaConfig):
    """
    Parameters of the ``controller`` node.

    Gains are kept per mode (``gains.<mode>.kp`` etc.), so a runtime mode change picks that
    mode's gains. A non-empty ``gains_file`` (the tuner's YAML) overrides the gains of the
    modes it holds.
    """

    joints: tuple = DEFAULT_JOINTS
    mode: str = 'lyapunov'
    gains_file: str = ''
    rules_file: str = ''
    model_free: bool = False
    torque_limits: tuple = TORQUE_LIMITS
    model: str = 'armstrong1986'
    gains_pd_kp: tuple = default_gains('pd').kp
    gains_pd_kd: tuple = default_gains('pd').kd
    gains_pd_ku: tuple = default_gains('pd').ku
    gains_flc_kp: tuple = default_gains('flc').kp
    gains_flc_kd: tuple = default_gains('flc').kd
    gains_flc_ku: tuple = default_gains('flc').ku
    gains_lyapunov_kp: tuple = default_gains('lyapunov').kp
    gains_lyapunov_kd: tuple = default_gains('lyapunov').kd
    gains_lyapunov_ku: tuple = default_gains('lyapunov').ku
    diagnostics_rate_hz: float = 1.0
    state_timeout: float = 0.1
    hold_rate_hz: float = 20.0
    max_state_age: float = 0.5
    effort_controller: str = DEFAULT_EFFORT_CONTROLLER
    joint_offsets: tuple = (0.0, 0.0, 0.0)
    joint_signs: tuple = (1.0, 1.0, 1.0)
    controller_state_rate_hz: float = 100.0
    autostart: bool = True
    configure_at_start: bool = False
    thread_priority: int = 50
    lock_memory: bool = False
    cpu_affinity: tuple = ()
    realtime_scope: str = 'process'
    executor: str = 'events'

    PARAMETERS: ClassVar[tuple] = (
        _JOINTS,
        ParamSpec('mode', 'lyapunov', 'control law; a change applies on the next cycle',
                  choices=MODES),
        ParamSpec('gains_file', '', 'YAML gains file (the tuner\'s format); overrides '
                  'gains.<mode>.* of the modes it holds; empty: none'),
        ParamSpec('rules_file', '', 'rule-table YAML (the format of puma-fuzzy-ctc rules '
                  '--yaml) replacing the table of the fuzzy modes; empty: each mode\'s own; '
                  'a change that fails its checks is refused and the old table kept'),
        ParamSpec('model_free', False, 'drop the nonlinear term (Coriolis, centrifugal and '
                  'gravity) from the law, keeping the inertia matrix (the paper\'s "model '
                  'free" reading; docs/paper_reading.md)'),
        ParamSpec('torque_limits', tuple(TORQUE_LIMITS), 'saturation limits per joint, N m',
                  length=3, low=1e-6, high=1e4),
        ParamSpec('model', 'armstrong1986', 'the controller\'s nominal model: a parameter '
                  'set name or YAML path', read_only=True),
        *gain_specs('pd'), *gain_specs('flc'), *gain_specs('lyapunov'),
        ParamSpec('diagnostics_rate_hz', 1.0, 'rate of the controller\'s /diagnostics (compute '
                  'time per tick), Hz', low=0.1, high=100.0, read_only=True),
        ParamSpec('state_timeout', 0.1, 'watchdog, s of wall time: without a valid '
                  '/joint_states for this long the controller reports state_stale and '
                  'commands the gravity hold G(q) of the last good state (checked every '
                  '5 ms); until then a rejected state is answered with the last good command',
                  low=0.02, high=10.0),
        ParamSpec('hold_rate_hz', 20.0, 'stale: the hold repeated at, Hz', low=10.0, high=200.0),
        ParamSpec('max_state_age', 0.5, 'a state whose stamp is further than this (s) from '
                  'the controller\'s clock, in the past or the future, is rejected',
                  low=1e-3, high=3600.0),
        _EFFORT_CONTROLLER,
        ParamSpec('joint_offsets', (0.0, 0.0, 0.0), 'per joint, the driver\'s angle (rad) at '
                  'the model\'s zero: q_model = sign * (q_driver - offset), applied to the '
                  'states in (control/joint_map.py)', length=3, low=-10.0, high=10.0,
                  read_only=True),
        ParamSpec('joint_signs', (1.0, 1.0, 1.0), 'per joint, +1 or -1 (the driver counts the '
                  'joint the other way): applied to the states in and to the torques out',
                  length=3, low=-1.0, high=1.0, read_only=True),
        ParamSpec('controller_state_rate_hz', 100.0, 'rate (in stamp time) of the live '
                  '~/controller_state/{reference,error,output} stream (JointState, like the '
                  'joint trajectory controller\'s controller_state); 0: off', low=0.0,
                  high=10000.0, read_only=True),
        ParamSpec('autostart', True, 'configure and activate at start (ros2 run); false: '
                  'stay unconfigured until the lifecycle transitions come (a launcher, '
                  'ros2 lifecycle set)', read_only=True),
        _CONFIGURE_AT_START,
        *_REALTIME,
        _EXECUTOR,
    )

    def _validate_more(self):
        check_joints(self.joints)
        check_ros_name(self.effort_controller)
        if any(x not in (1.0, -1.0) for x in self.joint_signs):
            raise UserError(f'parameter \'joint_signs\' must be +1.0 or -1.0 per joint; got '
                            f'{list(self.joint_signs)}')
        for mode in MODES:
            self.gains_for(mode)
        self.rule_table()

    def rule_table(self):
        """Return the rule table of ``rules_file`` (checked), or None when it is empty."""
        return load_rule_table(self.rules_file) if self.rules_file else None

    def gains_for(self, mode):
        """Return the `Gains` of ``mode``: from ``gains_file`` if it has the mode, else params."""
        from_file = gains_file_gains(self.gains_file)
        if mode in from_file:
            return from_file[mode]
        return Gains(getattr(self, f'gains_{mode}_kp'), getattr(self, f'gains_{mode}_kd'),
                     getattr(self, f'gains_{mode}_ku'))


@dataclass(frozen=True)
class ReferenceConfig(SchemaConfig):
    """
    Parameters of the ``reference`` node.

    ``scenario`` names an entry of ``scenario_file`` (default ``config/scenarios.yaml``);
    with ``scenario`` empty the trajectory is built from ``kind`` and the step/ramp
    parameters.
    """

    joints: tuple = DEFAULT_JOINTS
    scenario: str = 'step'
    scenario_file: str = ''
    kind: str = 'step'
    start: tuple = (0.0, 0.0, 0.0)
    target: tuple = (1.0, -1.0, 1.0)
    t_step: float = 0.0
    rate: tuple = (0.5, -0.5, 0.5)
    t_start: float = 0.0
    t_end: float = 2.0
    approach: bool = False
    approach_acceleration: float = 1.0
    joint_offsets: tuple = (0.0, 0.0, 0.0)
    joint_signs: tuple = (1.0, 1.0, 1.0)
    executor: str = 'events'

    PARAMETERS: ClassVar[tuple] = (
        _JOINTS,
        ParamSpec('scenario', 'step', 'scenario name in scenario_file; empty: build from '
                  'kind and the step/ramp parameters', read_only=True),
        ParamSpec('scenario_file', '', 'scenario YAML; empty: the package\'s '
                  'config/scenarios.yaml', read_only=True),
        ParamSpec('kind', 'step', 'step or ramp (when scenario is empty)',
                  choices=('step', 'ramp'), read_only=True),
        ParamSpec('start', (0.0, 0.0, 0.0), 'start pose, rad', length=3, low=-10.0,
                  high=10.0, read_only=True),
        ParamSpec('target', (1.0, -1.0, 1.0), 'step target, rad', length=3, low=-10.0,
                  high=10.0, read_only=True),
        ParamSpec('t_step', 0.0, 'step time, s', low=0.0, high=1e6, read_only=True),
        ParamSpec('rate', (0.5, -0.5, 0.5), 'ramp rate, rad/s', length=3, low=-100.0,
                  high=100.0, read_only=True),
        ParamSpec('t_start', 0.0, 'ramp start, s', low=0.0, high=1e6, read_only=True),
        ParamSpec('t_end', 2.0, 'ramp end, s', low=0.0, high=1e6, read_only=True),
        ParamSpec('approach', False, 'from the first joint_states to the scenario target '
                  '(control/approach.py)', read_only=True),
        ParamSpec('approach_acceleration', 1.0, 'rad/s^2', low=0.01, high=100.0, read_only=True),
        ControllerConfig.spec('joint_offsets'), ControllerConfig.spec('joint_signs'),
        _EXECUTOR,
    )

    def _validate_more(self):
        check_joints(self.joints)
        self.scenario_object()

    def scenario_object(self):
        """Return the `Scenario` these parameters describe."""
        if self.scenario:
            return load_scenario(self.scenario, path=self.scenario_file or None)
        if self.kind == 'step':
            spec = {'kind': 'step', 'start': list(self.start), 'target': list(self.target),
                    't_step': self.t_step}
        else:
            spec = {'kind': 'ramp', 'start': list(self.start), 'rate': list(self.rate),
                    't_start': self.t_start, 't_end': self.t_end}
        return Scenario.from_dict('parameters', spec)
