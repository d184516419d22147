"""
The ``recorder`` node: writes every topic of a run to one rosbag2 bag (MCAP, rosbags).

Messages are taken serialised (``raw=True``) and written as they arrive, so nothing is
deserialised or re-serialised; the log time is the receive time on the system clock (with
``use_sim_time``: the last recorded ``/clock``). The bag is closed (metadata.yaml, MCAP summary)
on SIGINT or SIGTERM; every ``flush_period`` the open MCAP chunk is written out, which
bounds what a SIGKILL loses. Losses (publisher sequence gaps, message-lost events) are
logged at close and stored as JSON in the bag's ``custom_data``
(key `puma_fuzzy_ctc.wire.RECORDER_STATS_KEY`). See docs/bags.md.

The bag shows the arm in Foxglove: from every `puma_fuzzy_ctc.bags.tf.TF_EVERY`-th recorded
state the recorder's writer computes each moving link's transform (the URDF of the recorded
``robot_description``, else the package's) and writes ``/tf`` (``tf2_msgs/msg/TFMessage``,
stamped with the state's stamp, log time the state's), and ``/tf_static`` once for the fixed
joints, as robot_state_publisher would publish them. This runs in the recorder's process at
its flush (`puma_fuzzy_ctc.bags.tf.TfWriter`), never in the plant or the controller. The
recorder also passes the states and commands on at ``display_rate_hz`` (50) on
``display/...`` for the live view (`puma_fuzzy_ctc.nodes.display_relay`), so a viewer adds
no reader to the 1 kHz streams.

In lockstep (``use_sim_time``) nothing but the round trip paces the plant, and a recorder
kept off the CPU for 25 ms used to lose a burst from the writers' histories. So the
recorder reports on ``recorder/progress`` (`wire.PROGRESS_TOPIC`) every ``progress_every``
steps (20) the stamp up to which the states, commands and /clock are in the bag
(`puma_fuzzy_ctc.nodes.recorder_progress`), and the plant runs no more than its
``lockstep_pace_lead`` ahead of it (docs/bags.md, Pacing).

The controller's parameters (mode, gains, rules, joints, joint mapping: every parameter it
has) are stored with the run: once the controller's standard parameter services answer, the
recorder lists and gets them (``rcl_interfaces`` ListParameters and GetParameters, called
asynchronously) and writes them into the same JSON under ``controller_parameters``
(`puma_fuzzy_ctc.bags.runs.CONTROLLER_PARAMETERS`); ``puma-fuzzy-ctc replay`` uses them.
Later changes are in the recorded ``/parameter_events``.

Every 0.5 s, and as soon as the parameters are stored, the recorder reports on
``/diagnostics`` (status ``recorder: recording``): messages received, topics, and
``controller_parameters`` (how many it stored; 0: not yet) and
``controller_parameters_ready``. The launcher waits for the latter before it starts the
plant, so that even a 0.1 s run's bag has them.

Parameters: ``output`` (new bag directory), ``topics`` (names to record; known run topics
need no publisher to be subscribed), ``discover`` (also record topics that appear later),
``flush_period`` (s), ``qos_depth``, ``executor`` (``events``, the default, uses about a
quarter of the CPU of ``single_threaded``, which gives every message its sequence number),
``controller_node`` (whose parameters to store; empty: none), ``display_rate_hz`` and
``progress_every`` (0: off).
"""

import json
import signal
import struct
import sys
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

from puma_fuzzy_ctc.bags import BagError, TopicLoss, check_output_path, qos_to_bag
from puma_fuzzy_ctc.bags.runs import CONTROLLER_PARAMETERS
from puma_fuzzy_ctc.bags.tf import TfWriter
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.nodes.convert import diagnostic_array, message_class
from puma_fuzzy_ctc.nodes.display_relay import display_relays
from puma_fuzzy_ctc.nodes.parameter_fetch import ParameterFetch as _ParameterFetch
from puma_fuzzy_ctc.nodes.parameters import _short
from puma_fuzzy_ctc.nodes.recorder_progress import progress_report
from puma_fuzzy_ctc.nodes.recorder_settings import RecorderSettings
from puma_fuzzy_ctc.nodes.spin import make_executor

from puma_fuzzy_ctc.wire import (DIAGNOSTICS_TOPIC, RECORDER_STATS_KEY, ROBOT_DESCRIPTION_TOPIC,
                                 STATE_TOPIC, TOPIC_TYPES, TRANSIENT_LOCAL_TOPICS)

__all__ = ['RecorderNode', 'main']

_CLOCK = struct.Struct('<iI')   # rosgraph_msgs/Clock after the CDR header
_DRAIN = 100   # messages taken per callback at most, so other topics get their turn
_DRAIN_LIMIT_S = 3.0   # after a stop signal, queued messages are taken for at most this long
_TF_BATCH = 100   # states kept for /tf at most before they are written (flush_period 0)


def _package_urdf():
    from puma_fuzzy_ctc.model.urdf import urdf_file
    return urdf_file().read_text()


class RecorderNode(Node):
    """Subscribes raw to the run's topics and writes one MCAP bag."""

    def __init__(self):
        try:
            super().__init__('recorder')
        except ParameterException as exc:
            # rclpy's own parameters (use_sim_time, start_type_description_service); the
            # message ends with ': <name>'
            raise BagError(_short(exc, str(exc).rpartition(': ')[2])) from None
        self._stop = None
        c = self.settings = RecorderSettings.declare(self)
        # wire names are relative (joint_states, ...): resolved in this node's namespace
        self.topics = [self.resolve_topic_name(t) for t in c.topics]
        self._types = {self.resolve_topic_name(t): ty for t, ty in TOPIC_TYPES.items()}
        self._latched = {self.resolve_topic_name(t) for t in TRANSIENT_LOCAL_TOPICS}
        self.discover, self.depth = c.discover, c.qos_depth
        self.executor_kind = c.executor
        self.events = c.executor == 'events'
        target = c.controller_node
        self._params = _ParameterFetch(self, self.resolve_topic_name(target)) if target else None
        self.output = check_output_path(c.output)
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.typesys import Stores, get_typestore
        self._typestore = get_typestore(Stores.ROS2_JAZZY)
        self._writer = Writer(self.output, version=9, storage_plugin=StoragePlugin.MCAP)
        self._writer.open()
        self._tf = TfWriter(self._writer, self._typestore, _package_urdf)
        self._tf_topics = {self.resolve_topic_name(STATE_TOPIC): self._tf_state,
                           self.resolve_topic_name(ROBOT_DESCRIPTION_TOPIC):
                               lambda _t, raw: self._tf.description(raw)}
        # the live view reads these 50 Hz copies, not the 1 kHz streams (display_relay.py)
        self._relays = display_relays(self, c.display_rate_hz)
        self._sim = self.get_parameter('use_sim_time').value
        self._sim_now = [None]
        self._progress, self._paced = progress_report(self, c.progress_every, self._sim)
        self._subs = {}    # topic -> (subscription, reliability, durability)
        self._stats = {}   # topic -> TopicLoss
        self._conns = {}   # topic -> rosbags connection
        self._warned = set()
        for topic in self.topics:
            if topic in self._types:
                self._subscribe(topic, self._types[topic], self._default_qos(topic))
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._poll()
        # wall-clock timers: with use_sim_time (lockstep) a ROS-time timer would wait for
        # /clock, so before the plant starts nothing would be polled, fetched or reported
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.5, self._poll, clock=steady)
        if c.flush_period > 0:
            self.create_timer(c.flush_period, self._flush, clock=steady)
        self.get_logger().info(f'recording {len(self._subs)} topics to {self.output}')

    def _default_qos(self, topic):
        tl = topic in self._latched
        return QoSProfile(depth=self.depth, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL if tl
                          else DurabilityPolicy.VOLATILE)

    def _write_for(self, topic):
        """Return ``write(conn, receive_time_ns, raw)`` of ``topic``'s messages."""
        writer_write = self._writer.write
        if topic in self._tf_topics:   # the states (and the URDF) feed /tf too
            also, plain_write = self._tf_topics[topic], writer_write

            def writer_write(conn, log_time, raw):
                plain_write(conn, log_time, raw)
                also(log_time, raw)
        if topic in self._relays:
            relay, recorded_write = self._relays[topic], writer_write

            def writer_write(conn, log_time, raw):
                recorded_write(conn, log_time, raw)
                relay(raw)
        if topic in self._paced:
            note, written_write = self._progress, writer_write

            def writer_write(conn, log_time, raw):
                written_write(conn, log_time, raw)
                note(topic, raw)
        if not self._sim:
            return writer_write
        sim_now, is_clock, clock = self._sim_now, topic == '/clock', self.get_clock()

        # Simulated receive time: the last /clock this recorder took (the node's
        # TimeSource lags behind the drained bursts), the node clock before that.
        def write(conn, _wall, raw):
            if is_clock:
                sec, nsec = _CLOCK.unpack_from(raw, 4)
                sim_now[0] = sec * 1_000_000_000 + nsec
            now = sim_now[0]
            writer_write(conn, now if now is not None else clock.now().nanoseconds, raw)
        return write

    def _subscribe(self, topic, msgtype, qos):
        try:
            cls = message_class(msgtype)
            if topic not in self._conns:
                self._conns[topic] = self._writer.add_connection(
                    topic, msgtype, typestore=self._typestore,
                    offered_qos_profiles=[qos_to_bag(qos)])
        except (ImportError, AttributeError, KeyError, ValueError) as exc:
            if topic not in self._warned:
                self._warned.add(topic)
                self.get_logger().warning(f'not recording {topic} ({msgtype}): {exc}')
            return
        else:
            # metadata.yaml (written at close) lists the QoS in use; the MCAP channel keeps
            # the first one.
            self._conns[topic].ext.offered_qos_profiles[:] = [qos_to_bag(qos)]
        stats = self._stats.setdefault(topic, TopicLoss(topic))
        conn, write = self._conns[topic], self._write_for(topic)
        holder = []

        def drain():
            # The executor hands over one message per wake-up; take what else is queued
            # here, with its message info (sequence number): one executor round per burst.
            handle = holder[0].handle
            with handle:
                for _ in range(_DRAIN):
                    got = handle.take_message(cls, True)
                    if got is None:
                        return
                    raw, info = got
                    stats.count(info['publication_sequence_number'])
                    write(conn, info['received_timestamp'], raw)

        def on_message(raw, info):
            stats.count(info['publication_sequence_number'])
            write(conn, info['received_timestamp'], raw)
            drain()

        def on_raw(raw):
            # Events executor: its callbacks get no message info (rclpy 7.1 fails on them),
            # so this message has no sequence number; drained ones do (see TopicLoss).
            stats.count(None)
            write(conn, time.time_ns(), raw)
            drain()

        def on_lost(event):
            stats.qos_lost += event.total_count_change

        old = self._subs.pop(topic, None)
        if old is not None:
            self.destroy_subscription(old[0])
        sub = self.create_subscription(
            cls, topic, on_raw if self.events else on_message, qos, raw=True,
            event_callbacks=SubscriptionEventCallbacks(message_lost=on_lost))
        holder.append(sub)
        self._subs[topic] = (sub, qos.reliability, qos.durability)

    def publish_status(self):
        """Publish the recorder's status on /diagnostics (RECORDER_STATUS)."""
        stored = len(self._params.values) if self._params and self._params.values else 0
        values = {'messages': sum(st.received for st in self._stats.values()),
                  'topics': len(self._subs), 'controller_parameters': stored,
                  # 1 once stored, or when none are wanted (controller_node empty)
                  'controller_parameters_ready': int(stored > 0 or self._params is None),
                  'output': str(self.output)}
        self._diag_pub.publish(diagnostic_array(
            self, 'recording', DiagnosticStatus.OK, f"{values['messages']} messages",
            values, 'puma560', self.get_clock().now().to_msg()))

    def _poll(self):
        """Subscribe to new topics and follow the publishers' QoS (as rosbag2 does)."""
        if self._params is not None:
            self._params.poll()
        self.publish_status()
        types = dict(self.get_topic_names_and_types())
        for topic, tlist in types.items():
            if topic not in self._subs and not (self.discover or topic in self.topics):
                continue
            if '/_' in topic:   # hidden topics
                continue
            pubs = self.get_publishers_info_by_topic(topic)
            if topic in self._stats:
                st = self._stats[topic]
                st.max_publishers = max(st.max_publishers, len(pubs))
            if not pubs:
                continue
            rel = (ReliabilityPolicy.RELIABLE
                   if all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in pubs)
                   else ReliabilityPolicy.BEST_EFFORT)
            dur = (DurabilityPolicy.TRANSIENT_LOCAL
                   if all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
                          for p in pubs) else DurabilityPolicy.VOLATILE)
            current = self._subs.get(topic)
            if current is not None and current[1:] == (rel, dur):
                continue
            msgtype = self._types.get(topic, tlist[0])
            if msgtype not in tlist:
                msgtype = tlist[0]
            if current is not None:
                self.get_logger().info(f'{topic}: following its publishers\' QoS '
                                       f'({rel.name.lower()}, {dur.name.lower()})')
            self._subscribe(topic, msgtype, QoSProfile(
                depth=self.depth, history=HistoryPolicy.KEEP_LAST, reliability=rel,
                durability=dur))

    def _tf_state(self, log_time, raw):
        self._tf.state(log_time, raw)
        if self._tf.pending >= _TF_BATCH:
            self._tf_flush()

    def _tf_flush(self):
        try:
            self._tf.flush()
        except UserError as exc:   # a URDF /tf cannot come from: record on without /tf
            self.get_logger().warning(f'no /tf in the bag: {exc}')
            self._tf.disable(str(exc))

    def _flush(self):
        self._tf_flush()
        storage = self._writer.storage
        # rosbags writes a chunk only every 1 MiB; close it early to bound a SIGKILL's loss.
        if storage is not None and storage.chunk.bio.tell():
            storage.close_chunk()
            storage.bio.flush()

    def close(self):
        """Stop recording, store the loss report and close the bag."""
        for sub, _, _ in self._subs.values():
            self.destroy_subscription(sub)
        self._subs.clear()
        report = {t: s.summary() for t, s in self._stats.items()}
        lost = {t: r['lost'] for t, r in report.items() if r['lost']}
        qos_lost = {t: r['qos_lost_events'] for t, r in report.items() if r['qos_lost_events']}
        self._tf_flush()
        record = {'topics': report, 'stop_signal': self._stop, 'tf_messages': self._tf.written}
        if self._tf.problem:
            self.get_logger().warning(f'/tf: {self._tf.problem}')
        if self._params is not None and self._params.values is not None:
            record[CONTROLLER_PARAMETERS] = self._params.values
        self._writer.set_custom_data(RECORDER_STATS_KEY, json.dumps(record, sort_keys=True))
        self._writer.close()
        total = sum(r['received'] for r in report.values())
        self.get_logger().info(
            f'bag closed: {self.output} ({total} messages); lost: '
            f'{lost or "none"}{"; qos lost events: " + str(qos_lost) if qos_lost else ""}')

    def request_stop(self, signum, _frame=None):
        self._stop = signal.Signals(signum).name


def _drain(node, executor, quiet=0.2, limit=_DRAIN_LIMIT_S):
    """
    Take what is still queued after a stop signal, until ``quiet`` s pass without a message.

    The publishers stop before the recorder (the launcher stops it last), so a recorder that
    runs behind on a loaded machine still has the run's last messages in its queues; this
    writes them instead of dropping them. Bounded by ``limit`` s.
    """
    end = time.monotonic() + limit
    count = sum(st.received for st in node._stats.values())
    last_new = time.monotonic()
    while time.monotonic() < end and time.monotonic() - last_new < quiet:
        executor.spin_once(timeout_sec=0.02)
        now_count = sum(st.received for st in node._stats.values())
        if now_count != count:
            count, last_new = now_count, time.monotonic()


def main(args=None):
    """Console script ``recorder``: record until SIGINT or SIGTERM."""
    rclpy.init(args=sys.argv if args is None else args,
               signal_handler_options=SignalHandlerOptions.NO)
    node = None
    stop = []
    signal.signal(signal.SIGINT, lambda s, f: stop.append(s))
    signal.signal(signal.SIGTERM, lambda s, f: stop.append(s))
    try:
        try:
            node = RecorderNode()
        except BagError as exc:
            print(f'recorder: error: {exc}', file=sys.stderr)
            return 2
        executor = make_executor(node.executor_kind)
        executor.add_node(node)
        # spin_once with a timeout returns to Python regularly, so the signal handlers run
        # (the events executor's spin() does not return on signals).
        while not stop:
            executor.spin_once(timeout_sec=0.1)
        node.request_stop(stop[0])
        _drain(node, executor)
        return 0
    finally:
        if node is not None and node._writer.storage is not None:
            node.close()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    sys.exit(main())
