"""
The ``replayer`` process of ``puma-fuzzy-ctc replay``: recorded states through a controller.

Started by `puma_fuzzy_ctc.cli.replay` beside a real ``controller`` process (its own ROS
domain, this host only) as ``python -m puma_fuzzy_ctc.nodes.replayer SPEC.json``. It
publishes the reference once (transient local), then each recorded ``JointState`` in stamp
order, as recorded (the same bytes, so the same stamp, names and values), preceded by a
``/clock`` at its stamp (the controller runs on simulated time), and waits for the command
naming that state in its layout label (`wire.stamp_tag`) before it sends the next one:
lockstep, so every state is answered by the controller's own code. A state unanswered
within ``answer_timeout`` is sent again (at most twice; a controller that already used it
answers with its last command, which names it), then skipped and reported; a state the
controller reports as rejected (its ``rejected_states`` on ``/diagnostics`` grew while
the replayer waited) is skipped at once, as resending it would be rejected again. When the
first three states all go unanswered the replay stops (the controller refuses these
states): within a few diagnostics periods when the controller says so, not after
``answer_timeout`` three times per state.

It writes a new bag (rosbags, MCAP, rosbag2 version 9) with the reference, the states and
the commands produced (receive times: the states' stamps, each command 1 us after its
state; the wall-clock round trips go to the result), and a result JSON (``SPEC['result']``).

SPEC keys: ``bag``, ``states_topic``, ``joints``, ``reference`` (``{'raw_topic': topic}``:
the bag's last message on that topic, or ``{'times': [...], 'positions': [[...]]}``),
``start_ns`` (the reference's start stamp), ``out`` (new bag directory), ``result``,
``custom`` (the bag's custom data), ``connect_timeout``, ``answer_timeout``.
"""

import json
import struct
import sys
import time
from pathlib import Path

import rclpy
from builtin_interfaces.msg import Duration
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from puma_fuzzy_ctc.bags.cdr import decode_joint_states, jazzy_typestore
from puma_fuzzy_ctc.bags.storage import load
from puma_fuzzy_ctc.wire import (CLOCK_TOPIC, COMMAND_TOPIC, COMMAND_TYPE, CONTROLLER_STATUS,
                                 DIAGNOSTICS_TOPIC, RECORDER_STATS_KEY, STATE_TOPIC, STATE_TYPE,
                                 TRAJECTORY_TOPIC, TRAJECTORY_TYPE, parse_stamp_tag)

__all__ = ['states_to_replay', 'main']

_RESENDS = 2
#: States unanswered in a row, from the first, after which the replay stops.
_GIVE_UP = 3


def states_to_replay(bag, topic, joints):
    """
    Return the raw states of ``topic`` to replay, sorted by stamp, and a list of warnings.

    Messages lacking a joint of ``joints`` and states whose stamp is not later than the
    previous one (the controller refuses those) are left out, with a warning each.
    """
    import numpy as np
    src = load(Path(bag), lambda types: {topic})
    msgs = src.messages.get(topic, [])
    stamp, _, _, ok, _ = decode_joint_states(msgs, tuple(joints), jazzy_typestore())
    warnings = list(src.warnings)
    if not ok.all():
        warnings.append(f'{int((~ok).sum())} states lack some of {list(joints)}: not replayed')
    idx = np.flatnonzero(ok)
    idx = idx[np.argsort(stamp[idx], kind='stable')]
    keep = np.ones(idx.size, dtype=bool)
    keep[1:] = np.diff(stamp[idx]) > 0
    if not keep.all():
        warnings.append(f'{int((~keep).sum())} states repeat the previous stamp: not replayed')
    idx = idx[keep]
    return [(int(stamp[i]), bytes(msgs[i][1])) for i in idx], warnings, src


def _bag_copy(raw):
    """
    Re-serialise an rclpy-serialised JointTrajectory with rosbags, for the new bag.

    rclpy's bytes can end in tens of bytes of slack after the last point, which rosbags-based
    readers refuse; the bag gets the exact CDR length instead.
    """
    import numpy as np
    msg = deserialize_message(raw, JointTrajectory)
    ts = jazzy_typestore()
    T = ts.types
    point = T['trajectory_msgs/msg/JointTrajectoryPoint']
    pts = [point(positions=np.array(p.positions, dtype=float),
                 velocities=np.array(p.velocities, dtype=float),
                 accelerations=np.array(p.accelerations, dtype=float),
                 effort=np.array(p.effort, dtype=float),
                 time_from_start=T['builtin_interfaces/msg/Duration'](
                     sec=p.time_from_start.sec, nanosec=p.time_from_start.nanosec))
           for p in msg.points]
    copy = T['trajectory_msgs/msg/JointTrajectory'](
        header=T['std_msgs/msg/Header'](stamp=T['builtin_interfaces/msg/Time'](
            sec=msg.header.stamp.sec, nanosec=msg.header.stamp.nanosec),
            frame_id=msg.header.frame_id),
        joint_names=list(msg.joint_names), points=pts)
    return bytes(ts.serialize_cdr(copy, TRAJECTORY_TYPE))


def _trajectory(spec, src):
    """Serialise the JointTrajectory of the reference, stamped ``spec['start_ns']``."""
    start = int(spec['start_ns'])
    ref = spec['reference']
    if 'raw_topic' in ref:
        raw = bytearray(src.messages[ref['raw_topic']][-1][1])
        struct.pack_into('<iI', raw, 4, *divmod(start, 1_000_000_000))   # header stamp
        return bytes(raw)
    msg = JointTrajectory()
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(start, 1_000_000_000)
    msg.joint_names = list(spec['joints'])
    for t, pos in zip(ref['times'], ref['positions']):
        ns = int(round(t * 1e9))
        msg.points.append(JointTrajectoryPoint(
            positions=[float(x) for x in pos],
            time_from_start=Duration(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
    return serialize_message(msg)


class Replayer:
    """Lockstep publisher of recorded states; collects the controller's commands."""

    def __init__(self, node, spec):
        self.node, self.spec = node, spec
        self.states, self.warnings, src = states_to_replay(spec['bag'], spec['states_topic'],
                                                           spec['joints'])
        ref_topic = spec['reference'].get('raw_topic')
        if ref_topic:
            src = load(Path(spec['bag']), lambda types: {ref_topic})
        self.trajectory = _trajectory(spec, src)
        reliable = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.clock_pub = node.create_publisher(Clock, CLOCK_TOPIC, reliable)
        self.state_pub = node.create_publisher(JointState, STATE_TOPIC, reliable)
        self.traj_pub = node.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, latched)
        self.cmd_sub = node.create_subscription(
            Float64MultiArray, COMMAND_TOPIC, self._on_command,
            QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        self.answers = {}      # state stamp -> (raw command, round trip ns)
        self.rejected = 0      # the controller's rejected_states, from its diagnostics
        node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics, 10)
        self._sent_at = 0
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(node)

    def _on_command(self, raw):
        msg = deserialize_message(raw, Float64MultiArray)
        label = msg.layout.dim[0].label if msg.layout.dim else ''
        stamp = parse_stamp_tag(label)
        if stamp is not None and stamp not in self.answers:
            self.answers[stamp] = (bytes(raw), time.monotonic_ns() - self._sent_at)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name == CONTROLLER_STATUS:
                for kv in status.values:
                    if kv.key == 'rejected_states' and kv.value.isdigit():
                        self.rejected = max(self.rejected, int(kv.value))

    def _spin_until(self, done, timeout):
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                return False
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def connect(self):
        """Wait until the controller listens and answers on the command topic."""
        ok = self._spin_until(lambda: (self.state_pub.get_subscription_count() > 0
                                       and self.cmd_sub.get_publisher_count() > 0
                                       and self.traj_pub.get_subscription_count() > 0),
                              self.spec.get('connect_timeout', 60.0))
        if not ok:
            raise SystemExit('replayer: the controller did not connect (states, commands and '
                             'trajectory topics) within the connect timeout')
        self.traj_pub.publish(self.trajectory)

    def _send(self, stamp, raw):
        clock = Clock()
        clock.clock.sec, clock.clock.nanosec = divmod(stamp, 1_000_000_000)
        self.clock_pub.publish(clock)
        self._sent_at = time.monotonic_ns()
        self.state_pub.publish(raw)

    def replay(self):
        """Send every state, each after the previous one's command; return counters."""
        timeout = float(self.spec.get('answer_timeout', 1.0))
        resent, unanswered, refused = 0, [], 0
        for stamp, raw in self.states:
            before = self.rejected
            for attempt in range(_RESENDS + 1):
                self._send(stamp, raw)
                self._spin_until(lambda: stamp in self.answers or self.rejected > before,
                                 timeout)
                if stamp in self.answers or self.rejected > before:
                    break      # answered, or refused (sending it again would be no use)
                resent += attempt < _RESENDS
            if stamp not in self.answers:
                refused += self.rejected > before
                unanswered.append(stamp)
                if not self.answers and len(unanswered) >= _GIVE_UP:
                    break      # the controller refuses these states: no use going on
        trips = sorted(t for _, t in self.answers.values())
        p50 = trips[len(trips) // 2] * 1e-6 if trips else None
        return {'states': len(self.states), 'answered': len(self.answers), 'resent': resent,
                'unanswered': len(unanswered), 'refused': refused,
                'first_unanswered': unanswered[:10],
                'round_trip_p50_ms': p50,
                'gave_up': not self.answers and len(unanswered) >= _GIVE_UP}

    def write_bag(self, counters):
        """Write the reference, the states and the commands as a new rosbag2 MCAP bag."""
        from rosbags.rosbag2 import StoragePlugin, Writer
        ts = jazzy_typestore()
        resolve = self.node.resolve_topic_name
        custom = dict(self.spec.get('custom') or {})
        custom[RECORDER_STATS_KEY] = json.dumps({'replay': counters,
                                                 **json.loads(custom.get(RECORDER_STATS_KEY)
                                                              or '{}')})
        with Writer(Path(self.spec['out']), version=9,
                    storage_plugin=StoragePlugin.MCAP) as w:
            traj = w.add_connection(resolve(TRAJECTORY_TOPIC), TRAJECTORY_TYPE, typestore=ts)
            states = w.add_connection(resolve(STATE_TOPIC), STATE_TYPE, typestore=ts)
            cmds = w.add_connection(resolve(COMMAND_TOPIC), COMMAND_TYPE, typestore=ts)
            first = self.states[0][0] if self.states else 0
            w.write(traj, first, _bag_copy(self.trajectory))
            for stamp, raw in self.states:
                w.write(states, stamp, raw)
                if stamp in self.answers:   # received "at" its state's stamp + 1 us
                    w.write(cmds, stamp + 1000, self.answers[stamp][0])
            for key, value in custom.items():
                w.set_custom_data(key, value)


def main(args=None):
    """Run a replay from the JSON spec named on the command line; return the exit code."""
    argv = sys.argv if args is None else args
    rest = rclpy.utilities.remove_ros_args(argv)
    if len(rest) != 2:
        print('usage: python -m puma_fuzzy_ctc.nodes.replayer SPEC.json', file=sys.stderr)
        return 2
    spec = json.loads(Path(rest[1]).read_text())
    rclpy.init(args=argv)
    node = rclpy.create_node('replayer')
    try:
        rep = Replayer(node, spec)
        started = time.monotonic()
        rep.connect()
        counters = rep.replay()
        counters['wall_time'] = round(time.monotonic() - started, 3)
        counters['warnings'] = rep.warnings
        rep.write_bag(counters)
        Path(spec['result']).write_text(json.dumps(counters))
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
