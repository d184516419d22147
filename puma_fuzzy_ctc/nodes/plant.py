"""
The ``plant`` node: the simulated PUMA-560, standing where the robot's driver stands.

Publishes ``joint_states`` (effort = the torque applied over the tick that ended at the
state), applies ``<effort_controller>/commands``, and reports its timing on ``/diagnostics``
(status ``plant: timing``). Topic names are relative: they follow the node's namespace.
A managed node (docs/ros.md, Lifecycle): ``configure`` builds the simulated arm at
``initial_position`` and loads the drive's compiled kernel; ``activate`` starts stepping once
the start condition holds (``start_min_subscribers`` matched subscriptions of
``joint_states`` and, in lockstep, a matched command publisher) and is refused with the
reason until then; ``deactivate`` stops stepping and publishing; ``cleanup`` and configure
build a fresh arm from the parameters. With ``autostart`` it configures at start and
activates as soon as the condition holds. Clocks (``clock`` parameter):

* ``realtime``: a 1 kHz loop on its own thread, sleeping to absolute deadlines on the
  monotonic clock (`puma_fuzzy_ctc.nodes.ticker`), put on the plant's grid at activation
  (a deadline is the end of a step); each tick takes the newest command from its
  subscription itself (no executor between the command and the tick, as ros2_control's
  update reads its command buffer), applies the latest command (zero-order hold) over the
  step that is due and publishes the new state stamped with the step's time on the 1 ms
  grid. The tick thread runs one SCHED_FIFO level above the node's other threads, and the
  process's switch interval is `SWITCH_INTERVAL_S`, so the executor's Python work holds a
  woken tick back for about that at most. A late tick (more than half a step after its
  deadline) integrates every step that is due with that command and publishes each of
  their states (the record has every step; none of them counts as fresh).
* ``lockstep``: publishes ``/clock``; advances one step only when the command computed for
  its last state arrives (commands name that state's stamp in their layout label), or when
  ``lockstep_timeout`` expires, which it counts. With a recorder reporting its progress
  (``recorder/progress``) it runs at most ``lockstep_pace_lead`` steps ahead of the bag,
  else it waits (at most ``lockstep_pace_timeout``): nothing else paces a lockstep run,
  and the writers keep 100 samples (`puma_fuzzy_ctc.simulation.command_watch.RecorderPace`).

This node converts messages and keeps time; what it does with a command (validity,
freshness, timeout, catch-up, hold, the counts) is decided by
`puma_fuzzy_ctc.simulation.command_watch`, the drive (torque clamp, hard stops, safe
reaction) is `puma_fuzzy_ctc.simulation.drive`, the offline simulation's; the commands'
intake and what it reports are `puma_fuzzy_ctc.nodes.plant_io`. ``command_semantics``
(docs/ros.md):

* ``drive`` (default): without a command newer than ``command_timeout`` (or on a lockstep
  timeout) the drive brakes and holds: G(q) plus a PD hold (``hold_kp``, ``hold_kd``)
  about the pose latched when the commands stopped, clamped. It never applies zero torque.
* ``forward``: ros2_control's JointGroupEffortController in front of the arm: the last
  command applied for ever (no timeout, no brake), read best effort with depth 1, braked
  until the first effort since activation (as a real drive is until enabled), and a
  command of the wrong length writes zero and deactivates the plant (as the controller
  manager deactivates a failing controller).

``pause_states`` (a test hook) stops publishing ``joint_states`` while the arm moves on.
"""

import sys
import time

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.clock import Clock, ClockType
from rclpy.qos import ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from puma_fuzzy_ctc.graph.schema import PlantConfig

from builtin_interfaces.msg import Time

from puma_fuzzy_ctc.wire import (CLOCK_TOPIC, DIAGNOSTICS_TOPIC, PROGRESS_TOPIC, STATE_TOPIC,
                                 command_topic)
from puma_fuzzy_ctc.model.params import load_parameter_set
from puma_fuzzy_ctc.simulation.command_watch import CommandWatch, RecorderPace
from puma_fuzzy_ctc.simulation.drive import Drive, Plant
from puma_fuzzy_ctc.nodes.plant_io import PlantIO
from puma_fuzzy_ctc.nodes.qos import (AdaptiveSubscription, PolledSubscription, latest_qos,
                                      realtime_qos)
from puma_fuzzy_ctc.nodes.spin import main_for
from puma_fuzzy_ctc.bags.codec import JointStateEncoder, encode_clock
from puma_fuzzy_ctc.nodes.managed import ManagedNode, TransitionCallbackReturn
from puma_fuzzy_ctc.nodes.ticker import DeadlineLoop

__all__ = ['PlantNode', 'main']

_NS = 1_000_000_000
#: The interpreter's switch interval in a realtime plant (Python's default: 5 ms). The tick
#: thread shares the interpreter lock with the executor's thread; when that thread runs
#: Python (the diagnostics: 0.2 ms hot, 0.7 ms in the running loop), a woken tick waited
#: up to 5 ms for the lock before the interpreter made the holder let go. 100 us: three
#: alternating 10 s runs had 8, 1 and 0 late ticks against 10, 9 and 61 with 5 ms
#: (docs/benchmarks.md).
SWITCH_INTERVAL_S = 1e-4
_OK = TransitionCallbackReturn.SUCCESS


class PlantNode(PlantIO, ManagedNode):
    """ROS shell around `puma_fuzzy_ctc.simulation.drive.Plant`, a managed node."""

    CONFIG = PlantConfig

    def __init__(self):
        super().__init__('plant')
        self._plant = self._pub = self._clock_pub = self._cmd_sub = self._loop = None
        self._progress_sub = None
        self._entities = []        # what configure created: (destroy method, entity)
        self.started = self.finished = self.diverged = False
        self._t_start = self._t_end = None
        self._activator = None
        self.n = {'cycles': 0}
        # what is done with the commands (freshness, timeout, catch-up, hold) and its counts
        self._watch = CommandWatch(1, 1)
        self._pace = RecorderPace()   # lockstep: how far ahead of the recorder's bag
        self._paused = False       # pause_states: the test hook of a stalled state stream
        self._fault = None         # forward: why the effort controller must deactivate
        self.init_io()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._ros_clock = self.get_clock()
        # diagnostics in every lifecycle state (they report it)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self.create_timer(1.0 / self.config.diagnostics_rate_hz, self._publish_diagnostics,
                          clock=self._steady)

    @property
    def running(self):
        """Whether the plant steps: started and active, not finished."""
        return self.started and self.active and not self.finished

    def configure(self):
        """Build the simulated arm from the parameters, load its kernels, create the topics."""
        c = self.config
        pset = load_parameter_set(c.parameter_set)
        p = pset.values if c.uncertainty_seed < 0 else pset.sample(c.uncertainty_seed)
        # the MuJoCo engine compiles the URDF here, at configure, never in a tick
        self._plant = Plant(p, c.initial_position, c.initial_velocity, c.dt, c.substeps,
                            _drive(c), engine=c.engine)
        self._plant.warm_up()   # the kernels and MuJoCo's first step, before the first tick
        self.started = self.finished = self.diverged = False
        self._t_start = self._t_end = None
        self._lockstep = c.clock == 'lockstep'
        self._dt_ns = int(round(c.dt * _NS))
        self._max_steps = int(round(c.duration / c.dt)) if c.duration > 0 else -1
        self._lock_timeout_ns = int(c.lockstep_timeout * _NS)
        self._forward = c.command_semantics == 'forward'
        self._watch.configure(self._dt_ns, int(c.command_timeout * _NS), held=self._forward)
        self._watch.reset(0)
        self._configure_pace(c)
        self._pace.reset()
        self._paused = c.pause_states
        # states, commands and /clock go out and come in as CDR bytes (bags/codec.py)
        self._encoder = JointStateEncoder(list(c.joints))
        self._last_stamp = None   # stamp of the last published state, ns
        self._last_pub = 0        # wall time of the last publication (perf ns)
        self._last_tick = 0
        self._t0 = 0              # ROS time of step 0, ns: the stamps
        self._t0_mono = 0         # monotonic time of step 0, ns: the deadlines
        self.reset_ring()
        self._create_topics(c)
        self._publish_description(c.description_file)
        self.get_logger().info(
            f'plant configured: clock={c.clock}, {c.command_semantics} semantics, '
            f'{c.rate_hz:g} Hz, parameter set '
            f'{pset.name}{"" if c.uncertainty_seed < 0 else f" draw {c.uncertainty_seed}"}; '
            f'activates once {STATE_TOPIC} has {c.start_min_subscribers} subscriber(s)'
            f'{" and a command publisher is matched" if self._lockstep else ""}')

    def _create_topics(self, c):
        """Create the state, /clock and command topics, the timers and the tick thread."""
        pub, sub, timer = self.destroy_publisher, self.destroy_subscription, self.destroy_timer
        self._pub = self.create_publisher(JointState, STATE_TOPIC, realtime_qos())
        self._entities = [(pub, self._pub)]
        if self._lockstep:
            self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, realtime_qos())
            self._entities.append((pub, self._clock_pub))
        self._command_topic = command_topic(c.effort_controller)
        # reliable or best effort, as the command publishers offer; in realtime the tick
        # takes the newest command itself (no executor callback). Forward: best effort,
        # depth 1, as a JointGroupEffortController's reader (SystemDefaultsQoS, Fast DDS)
        if self._forward:
            self._cmd_sub = PolledSubscription(self, Float64MultiArray, self._command_topic,
                                               latest_qos(ReliabilityPolicy.BEST_EFFORT),
                                               raw=True)
            self._entities.append((timer, self.create_timer(0.02, self._deactivate_on_fault,
                                                            clock=self._steady)))
        else:
            self._cmd_sub = AdaptiveSubscription(
                self, Float64MultiArray, self._command_topic,
                self._on_command if self._lockstep else None, raw=True)
        self._entities.append((lambda s: s.destroy(), self._cmd_sub))
        if c.probe_topic:
            self._entities.append((sub, self.create_subscription(
                Float64MultiArray, c.probe_topic, self._on_probe, latest_qos())))
        if self._lockstep:
            self._entities.append((timer, self.create_timer(
                min(c.lockstep_timeout / 4, 0.05), self._watchdog, clock=self._steady)))
            self._progress_sub = self.create_subscription(Time, PROGRESS_TOPIC,
                                                          self._on_progress, latest_qos())
            self._entities.append((sub, self._progress_sub))
        else:  # the tick on its own thread, absolute deadlines (nodes/ticker.py)
            sys.setswitchinterval(SWITCH_INTERVAL_S)
            self._loop = DeadlineLoop(self._dt_ns, self._tick, 'plant_tick').start()

    def cleanup(self):
        """Stop the tick, destroy the topics and timers; the next configure builds a fresh arm."""
        if self._loop is not None:
            self._loop.stop()
            self._loop = None
        for destroy, entity in self._entities:
            destroy(entity)
        self._entities = []
        self._pub = self._clock_pub = self._cmd_sub = self._progress_sub = None
        self._plant = None
        self.started = False

    def start_condition(self):
        """Return None when the plant may step, else why not (the start condition)."""
        have, need = self._pub.get_subscription_count(), self.config.start_min_subscribers
        if have < need:
            return f'waiting: {STATE_TOPIC} has {have} of {need} matched subscriptions'
        if self._lockstep and self._cmd_sub.get_publisher_count() < 1:
            return f'waiting: no publisher of {self._command_topic} matched'
        return None

    def activate(self):
        """
        Start stepping, once the start condition holds (else refuse with the reason).

        The first activation publishes the initial state; a later one resumes from the
        current state: in realtime without integrating the time spent inactive, in
        lockstep with one step of the safe reaction (a new state the controller answers).
        """
        reason = self.start_condition()
        if reason is not None:
            return reason
        if self._loop is not None:  # this thread's realtime options, for the tick's thread,
            self._loop.adopt_policy(boost=1)   # one level above the threads that serve it
        if not self.started:
            self.started = True
            self._t_start = time.perf_counter()
            stamp = 0 if self._lockstep else self._now()
            self._t0 = stamp
            self._watch.reset(time.time_ns())  # commands sent before this are old
            if self._lockstep and self._progress_sub.get_publisher_count() > 0:
                self._pace.report(stamp - 1)   # a recorder is there and has nothing yet
            self._align(0)
            self._publish_state(stamp, self._plant.gravity())
        elif self._lockstep:
            self._last_pub = time.perf_counter_ns()  # the watchdog steps it if need be
        else:
            self._t0 = self._now() - self._plant.steps * self._dt_ns
            self._align(self._plant.steps)
            self._watch.reset(time.time_ns())  # none from before the pause: the safe reaction
        return None

    def _align(self, steps):
        """Start the grid now, at step ``steps``: the tick's deadlines end the next steps."""
        mono = time.monotonic_ns()
        self._t0_mono = mono - steps * self._dt_ns
        self._last_tick = mono
        if self._loop is not None:
            self._loop.align(self._t0_mono)

    def deactivate(self):
        """
        Stop stepping and publishing; the arm's state is kept for a later activate.

        Forward semantics: the effort controller's deactivation writes zero effort, the
        command (kept, and applied after a later activation) until a new one comes.
        """
        if self._forward and self._plant is not None:
            self._watch.reset(time.time_ns())
            self._plant.applied[:] = 0.0

    def autostart_activate(self):
        """Try to activate every 50 ms until the start condition holds."""
        def attempt():
            if self.active or not self.configured or self.trigger_activate() == _OK:
                self.destroy_timer(self._activator)
                self._activator = None
        self._activator = self.create_timer(0.05, attempt, clock=self._steady)

    def apply_config(self, old, new):
        if self._plant is None:  # unconfigured: configure reads the parameters
            return
        self._watch.configure(self._dt_ns, int(new.command_timeout * _NS), self._forward)
        self._lock_timeout_ns = int(new.lockstep_timeout * _NS)
        self._configure_pace(new)
        self._plant.set_drive(_drive(new))
        if new.pause_states != self._paused:
            self._paused = new.pause_states
            self.get_logger().warning(f'test hook pause_states={new.pause_states}: '
                                      f'{"no" if self._paused else "publishing"} joint_states '
                                      '(the arm keeps moving)')

    def _now(self):
        """ROS time, ns: the system clock unless sim time is active (0.1 us, not 6 us)."""
        clock = self._ros_clock
        return clock.now().nanoseconds if clock.ros_time_is_active else time.time_ns()

    def _tick(self):
        if not self.running:  # rclpy has no lifecycle timer: gated here
            return
        mono = time.monotonic_ns()
        self._take_command()
        now = time.time_ns()  # the clock of the commands' arrival times
        self.h['period'].add(mono - self._last_tick)
        self._last_tick = mono
        # the watch decides how many steps are due (a late tick catches up) and with which
        # torque (None: the drive's safe reaction); each step's state is published
        plan = self._watch.plan(mono, now, self._plant.steps, (self._t0_mono, self._t0),
                                self._last_stamp)
        if plan is None:
            return
        steps, tau, age = plan
        if age is not None:
            self.h['command_age'].add(age)
        for _ in range(steps):
            if not self._step(tau, self._t0 + (self._plant.steps + 1) * self._dt_ns):
                return

    def _configure_pace(self, c):
        """Set the recorder pace from `PlantConfig` ``c`` (lockstep only; else off)."""
        self._pace.configure(c.lockstep_pace_lead * self._dt_ns if self._lockstep else 0,
                             int(c.lockstep_pace_timeout * _NS))

    def _watchdog(self):
        now = time.perf_counter_ns()
        if self._pace.waiting:   # the controller answered; the recorder is behind
            self._release_kept(now)
            return
        waited = now - self._last_pub
        if self.running and self._watch.lockstep_timed_out(waited, self._lock_timeout_ns):
            self._step(None, self._last_stamp + self._dt_ns)

    def _step(self, tau, stamp):
        """
        Run one drive tick with command ``tau`` (None: the safe reaction).

        Publish the state, stamped ``stamp`` (ns); return whether the plant goes on.
        """
        try:
            if tau is None:
                self._plant.hold()
            else:
                self._plant.step(tau)
        except FloatingPointError as exc:
            self.diverged = self.finished = True
            self._t_end = time.perf_counter()
            self.get_logger().error(f'{exc}; the plant stops')
            return False
        self.n['cycles'] += 1
        # the state first: the controller answers it before it takes the /clock message (its
        # clock is then one step behind the stamp, within the gate's future tolerance)
        self._publish_state(stamp, self._plant.applied.tolist())
        if self._clock_pub is not None:
            self._clock_pub.publish(encode_clock(stamp))
        if self._plant.steps == self._max_steps:
            self.finished = True
            self._t_end = time.perf_counter()
            self.get_logger().info(f'duration reached at t = {self._plant.t:.3f} s; '
                                   'the plant stops stepping')
            return False
        return True

    def _publish_state(self, stamp, tau):
        data = self._encoder.encode(stamp, self._plant.q.tolist(), self._plant.qd.tolist(), tau)
        self._last_stamp = stamp
        if self._lockstep:  # wall time per step: publication to publication (the watchdog's)
            now = time.perf_counter_ns()
            if self._last_pub:
                self.h['lockstep_step'].add(now - self._last_pub)
            self._last_pub = now
        else:  # publication times of recent states, for the round trip
            self.remember_publication(stamp)
        if self._paused:  # the test hook: a stalled state stream, the arm moves on
            return
        t0 = time.perf_counter_ns()
        self._pub.publish(data)
        self.h['publish'].add(time.perf_counter_ns() - t0)


def _drive(c):
    """Return the drive's settings from a `PlantConfig`."""
    return Drive(torque_limits=c.torque_limits, position_lower=c.position_lower_limits,
                 position_upper=c.position_upper_limits, hold_kp=c.hold_kp,
                 hold_kd=c.hold_kd)


def main(args=None):
    """Console script ``plant``."""
    return main_for(PlantNode, 'plant', args)


if __name__ == '__main__':
    sys.exit(main())
