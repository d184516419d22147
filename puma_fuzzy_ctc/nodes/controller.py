"""
The ``controller`` node: computed-torque control (pd, flc, lyapunov) at the state's rate.

On every ``joint_states`` message it matches the joints by name, samples the desired
trajectory (``reference/trajectory``, transient local) at the message's stamp, computes the
torque with `puma_fuzzy_ctc.control.laws.ComputedTorqueController` and publishes it on
``<effort_controller>/commands`` in the order of ``joints``. Topic names are relative (they
follow the node's namespace); the status goes to ``/diagnostics`` as ``controller: timing``. The
command's layout label names the state's stamp, so the plant can pair them (ros2_control
ignores the label).

A managed node (docs/ros.md, Lifecycle): ``configure`` builds the law and loads its
compiled kernels and creates the topics; only an *active* controller answers states (rclpy
has no lifecycle subscription, so ``_on_state`` checks); ``deactivate`` and shutdown end
with one last command, the gravity hold G(q) of the last good state, the least harmful
command a JointGroupEffortController (no timeout) can be left with. ``autostart`` (default
true) configures and activates at start.

A trajectory stamped zero starts at the first state the controller uses it for; otherwise
at its stamp. Until a trajectory arrives the controller sends nothing (the plant then holds
against gravity); it answers the last state as soon as the trajectory arrives, so a lockstep
run does not lose its first step. Parameter changes through the standard parameter
services are validated against the schema and apply on the next state.

Bad input (docs/reliability.md): a state is used only if it names every joint of ``joints``
once, has a position and a velocity for every name, finite values for our joints, a stamp
later than the last good state's and within ``max_state_age`` of the controller's clock.
A rejected state is counted by reason (``rejected_<reason>``, in the diagnostics), warned
about at most once per second, and answered with the last good command (unchanged, still
naming its own state) while the last good state is younger than ``state_timeout``; after
that the controller sends nothing, so the plant's drive holds against gravity. The
watchdog reports ``state_stale`` when no good state came for ``state_timeout``; the next
good state resumes control. A trajectory that lacks a joint or is not a valid
reference is refused and the previous one kept.
"""

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from puma_fuzzy_ctc.control.gate import MAX_TRAJECTORY_BYTES, check_reference
from puma_fuzzy_ctc.control.joint_map import JointMap
from puma_fuzzy_ctc.control.laws import ComputedTorqueController
from puma_fuzzy_ctc.control.step import COUNTS, RESEND, SEND, ControlStep
from puma_fuzzy_ctc.graph.schema import ControllerConfig
from puma_fuzzy_ctc.wire import (DIAGNOSTICS_TOPIC, STATE_TOPIC, TRAJECTORY_TOPIC, command_topic,
                                 stamp_tag)
from puma_fuzzy_ctc.model.params import load_parameter_set
from puma_fuzzy_ctc.model.dynamics import Puma560
from puma_fuzzy_ctc.nodes.convert import diagnostic_array, trajectory_to_reference
from puma_fuzzy_ctc.nodes.histogram import Histogram
from puma_fuzzy_ctc.nodes.qos import realtime_qos, trajectory_qos
from puma_fuzzy_ctc.nodes.spin import main_for
from puma_fuzzy_ctc.nodes.throttle import Throttle
from puma_fuzzy_ctc.nodes.cdr import CdrError, decode_joint_state, encode_float64_multi_array
from puma_fuzzy_ctc.nodes.controller_state import ControllerStatePublisher
from puma_fuzzy_ctc.nodes.managed import ManagedNode
from puma_fuzzy_ctc.nodes.qos import AdaptiveSubscription

__all__ = ['ControllerNode', 'main']


class ControllerNode(ManagedNode):
    """ROS shell around `ComputedTorqueController`."""

    CONFIG = ControllerConfig

    def __init__(self):
        super().__init__('controller')
        self._ctrl = self._pub = self._step = self._watchdog_timer = self._state_sub = None
        self._live = None            # the ~/controller_state stream
        self._subs = []
        # the node's own counts; the step's (control/step.py) carry over a configure
        self.n = {'rejected_trajectories': 0, 'inactive_states': 0}
        self._step_n = dict.fromkeys(COUNTS, 0)
        self._warn_rejected = Throttle(1.0)
        # compute: wall time (includes preemption); compute_cpu: this thread's CPU time, the
        # work itself (docs/benchmarks.md compares the two)
        self.h = {'compute': Histogram(1_000, 5000), 'compute_cpu': Histogram(1_000, 5000),
                  'callback': Histogram(1_000, 5000)}
        # diagnostics in every lifecycle state (they report it)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._diag_timer = self.create_timer(1.0 / self.config.diagnostics_rate_hz,
                                             self._publish_diagnostics,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))

    def configure(self):
        """Build the law from the parameters, load its kernels, create the loop's topics."""
        c = self.config
        model = load_parameter_set(c.model)
        self._ctrl = ComputedTorqueController(c.mode, c.gains_for(c.mode), c.torque_limits,
                                              model, rules=c.rule_table(),
                                              model_free=c.model_free)
        self._arm = Puma560(self._ctrl.model)
        z = [0.0, 0.0, 0.0]
        self._ctrl.compute(z, z, z, z, z)  # load the compiled kernels before the first state
        self._arm.gravity(z)
        # commands go out as CDR bytes (nodes/cdr.py); the last one is kept for a re-send
        self._cmd = None
        self._label = ''             # the last command's label (the state it answered)
        # gate, joint map both ways, reference, law, resend and stale policy
        self._step = ControlStep(self._ctrl, self._arm, c.joints, c.max_state_age,
                                 JointMap(c.joint_offsets, c.joint_signs),
                                 int(c.state_timeout * 1e9), 0)
        self._step.n = self._step_n
        self._clock = self.get_clock()
        self._live = ControllerStatePublisher(self, c.joints, c.controller_state_rate_hz)
        self._pub = self.create_publisher(Float64MultiArray, command_topic(c.effort_controller),
                                          realtime_qos())
        # reliable or best effort, as the state publishers offer (a sensor-style driver)
        # states come in as CDR bytes, decoded by nodes/cdr.py (not by rclpy: about 4 x
        # cheaper, docs/benchmarks.md)
        self._state_sub = AdaptiveSubscription(self, JointState, STATE_TOPIC, self._on_state,
                                               raw=True)
        self._subs = [
            # raw: the size is checked before rclpy decodes the message (issue 13, item 6)
            self.create_subscription(JointTrajectory, TRAJECTORY_TOPIC, self._on_trajectory,
                                     trajectory_qos(), raw=True)]
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watchdog_timer = self.create_timer(c.state_timeout / 4, self._watchdog,
                                                 clock=steady)
        if self._diag_timer.timer_period_ns != int(1e9 / c.diagnostics_rate_hz):
            self.destroy_timer(self._diag_timer)
            self._diag_timer = self.create_timer(1.0 / c.diagnostics_rate_hz,
                                                 self._publish_diagnostics, clock=steady)
        self.get_logger().info(f'controller configured: mode={c.mode}, joints={list(c.joints)}')

    def activate(self):
        """Command from the next state on (a fresh start: no stale state, no old command)."""
        self._step.restart()
        self._live.restart()

    def deactivate(self):
        """Stop commanding; the last command sent is the gravity hold of the last state."""
        self._send_hold()
        self._step.restart()

    def cleanup(self):
        """Destroy the loop's topics and timers, drop the law."""
        for sub in self._subs:
            self.destroy_subscription(sub)
        self._subs = []
        if self._state_sub is not None:
            self._state_sub.destroy()
            self._state_sub = None
        if self._watchdog_timer is not None:
            self.destroy_timer(self._watchdog_timer)
            self._watchdog_timer = None
        if self._pub is not None:
            self.destroy_publisher(self._pub)
            self._pub = None
        if self._live is not None:
            self._live.destroy()
            self._live = None
        self._ctrl = self._step = None

    def _send_hold(self):
        """
        Publish G(q) of the last good state, clamped to ``torque_limits``.

        The least harmful last command the ros2_control stack allows: a
        JointGroupEffortController keeps applying the last command it got (it has no
        timeout), and this one holds the arm against gravity at its last pose instead of
        pushing it with a stale control law's torque; silence would keep that stale torque,
        and zero would let the arm fall. The label names the state it was computed from.
        """
        data = self._step.hold() if self._step is not None and self._pub is not None else None
        if data is None:
            return
        self._cmd = encode_float64_multi_array(data, self._label)
        self._pub.publish(self._cmd)
        self.get_logger().info('last command: gravity hold G(q) of the last state '
                               f'{[round(x, 3) for x in data]} N m')

    def apply_config(self, old, new):
        if self._ctrl is None:  # unconfigured: configure reads the parameters
            return
        if new.mode != old.mode:
            self._ctrl.set_mode(new.mode)
            self.get_logger().info(f'mode changed: {old.mode} -> {new.mode}')
        self._ctrl.set_gains(new.gains_for(new.mode))
        if new.rules_file != old.rules_file:  # checked by the schema before it applies
            self._ctrl.set_rules(new.rule_table())
            source = new.rules_file or 'the default table of each mode'
            self.get_logger().info(f'rule table: {source}')
        self._ctrl.model_free = new.model_free
        self._ctrl.limits = np.array(new.torque_limits, dtype=float)
        self._step.gate.set_max_age(new.max_state_age)
        self._step.timeout_ns = int(new.state_timeout * 1e9)
        if new.state_timeout != old.state_timeout:
            self._watchdog_timer.cancel()
            self.destroy_timer(self._watchdog_timer)
            self._watchdog_timer = self.create_timer(
                new.state_timeout / 4, self._watchdog,
                clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _on_trajectory(self, raw):
        # rclpy decodes about 50 000 points a second, inside this executor: a message over
        # the size limit is refused from its bytes, before any decoding
        if len(raw) > MAX_TRAJECTORY_BYTES:
            self.n['rejected_trajectories'] += 1
            self.get_logger().error(f'ignoring a trajectory of {len(raw)} bytes, over the '
                                    f'{MAX_TRAJECTORY_BYTES} byte limit (the previous one '
                                    'stays)', throttle_duration_sec=1.0)
            return
        msg = deserialize_message(raw, JointTrajectory)
        try:
            ref, start = trajectory_to_reference(msg, self.config.joints)
            check_reference(ref)
        except ValueError as exc:
            self.n['rejected_trajectories'] += 1
            self.get_logger().error(f'ignoring trajectory (the previous one stays): {exc}')
            return
        pending = self._step.set_reference(ref, start)
        self.get_logger().info(f'trajectory received: {len(msg.points)} knots, '
                               f'{"starts with the next state" if not start else "stamped"}')
        if pending is not None:
            self._use_state(pending, time.perf_counter_ns(), time.thread_time_ns())

    def _now(self):
        """ROS time, ns: the system clock unless sim time is active (0.1 us, not 6 us)."""
        clock = self._clock
        return clock.now().nanoseconds if clock.ros_time_is_active else time.time_ns()

    def _warn(self, reason, msg):
        """Warn about a refused state, at most once a second (before the text is built)."""
        n = self._step.n
        if not self._warn_rejected():
            return
        if reason == 'torques':
            detail = 'the law gave a non-finite torque: never sent'
        elif reason == 'malformed':
            detail = f'not a well-formed serialized JointState ({msg})'
        else:
            detail = self._step.gate.detail(reason, msg.name, msg.position, msg.velocity,
                                            msg.stamp_ns)
        self.get_logger().warning(f'rejected joint_states ({reason}): {detail}; '
                                  f'{n["rejected_states"]} rejected so far')

    def _watchdog(self):
        if self._step.stale:
            return
        self._step.tick(time.monotonic_ns())
        if self._step.stale:
            self.get_logger().warning(
                f'no valid joint_states for {self.config.state_timeout:g} s: commands stop '
                '(the drive holds against gravity) until a valid state arrives',
                throttle_duration_sec=1.0)

    def _on_state(self, raw):
        if not self.active:  # rclpy has no lifecycle subscription: gated here
            self.n['inactive_states'] += 1
            return
        t0 = time.perf_counter_ns()
        c0 = time.thread_time_ns()
        try:
            msg = decode_joint_state(raw, self._step.gate.max_names)
        except CdrError as exc:
            if self._step.refuse('malformed', time.monotonic_ns()) == RESEND:
                self._pub.publish(self._cmd)
            self._warn('malformed', exc)
            return
        self._use_state(msg, t0, c0)

    def _use_state(self, msg, t0, c0):
        """Answer state ``msg`` (a `JointStateView`); ``t0``, ``c0``: its arrival (timers)."""
        step = self._step
        recoveries = step.n['recoveries']
        reason, action = step.decide(msg, self._now(), time.monotonic_ns())
        if action == RESEND:  # the last good command, naming its own state
            self._pub.publish(self._cmd)
        if reason is not None:
            self._warn(reason, msg)
        if action != SEND:
            return
        t1 = time.perf_counter_ns()
        c1 = time.thread_time_ns()
        self._label = stamp_tag(msg.stamp_ns)
        self._cmd = encode_float64_multi_array(step.tau, self._label)
        self._pub.publish(self._cmd)
        gate = step.gate
        self._live.maybe_publish(msg.stamp_ns, gate.q, gate.qd, step.r, step.rd, step.tau)
        self.h['compute'].add(t1 - t0)
        self.h['compute_cpu'].add(c1 - c0)
        self.h['callback'].add(time.perf_counter_ns() - t0)
        if step.n['recoveries'] > recoveries:
            self.get_logger().info('valid joint_states again: control resumes')

    def figures(self):
        """Cycle counts and compute time per tick (what its /diagnostics status reports)."""
        out = {'mode': self._ctrl.mode if self._ctrl else self.config.mode,
               'lifecycle_state': self.lifecycle_state(), **self._step_n, **self.n,
               'state_stale': self._step.stale if self._step else True,
               'command_subscribers': self._pub.get_subscription_count() if self._pub else 0,
               'controller_state_cycles': self._live.published if self._live else 0,
               **self.realtime}
        for name, hist in self.h.items():
            out.update(hist.summary(name, scale=1e-3, unit='us'))
        return out

    def _publish_diagnostics(self):
        fig = self.figures()
        # WARN: stale after good states, or rejected input
        stale = self._step is not None and self._step.went_stale()
        level = (DiagnosticStatus.WARN if stale or fig['rejected_states']
                 else DiagnosticStatus.OK)
        self._diag_pub.publish(diagnostic_array(
            self, 'timing', level, f"mode={fig['mode']} cycles={fig['cycles']}", fig,
            'puma560', self.get_clock().now().to_msg()))


def main(args=None):
    """Console script ``controller``."""
    return main_for(ControllerNode, 'controller', args)


if __name__ == '__main__':
    sys.exit(main())
