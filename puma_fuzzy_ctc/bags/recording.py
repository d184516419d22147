"""
The recording format: what the recorder writes besides the messages (no rclpy).

`check_output_path` (a new bag directory), `TopicLoss` (the per-topic loss accounting that
goes into the bag's ``custom_data`` under `wire.RECORDER_STATS_KEY`), `qos_to_bag` (the
publishers' offered QoS, stored per topic so that ``ros2 bag play`` re-offers them) and
`RecordedProgress` (how far a lockstep run is in the bag, which paces the plant). Kept
apart from `puma_fuzzy_ctc.nodes.recorder` so the format is defined without rclpy.
"""

import os
import struct
from pathlib import Path

from puma_fuzzy_ctc.bags.codec import CdrError, decode_float64_multi_array
from puma_fuzzy_ctc.errors import BagError
from puma_fuzzy_ctc.wire import TOPIC_TYPES, parse_stamp_tag

__all__ = ['DEFAULT_TOPICS', 'check_output_path', 'TopicLoss', 'qos_to_bag',
           'RecordedProgress', 'header_stamp', 'command_stamp']

#: A header's stamp (int32 sec, uint32 nanosec) right after the CDR encapsulation header:
#: ``sensor_msgs/JointState`` and ``rosgraph_msgs/Clock`` start with it.
_STAMP = struct.Struct('<iI')

#: Topics the recorder records by default (those of `wire.TOPIC_TYPES`).
DEFAULT_TOPICS = tuple(TOPIC_TYPES)


def check_output_path(path):
    """
    Check that a new bag directory can be created at ``path``; return it as a Path.

    Raises
    ------
    BagError
        If ``path`` exists already, or its nearest existing ancestor is not a writable
        directory.

    """
    p = Path(path).expanduser()
    if not str(path):
        raise BagError('output bag path is empty; give a new directory name')
    if p.exists() or p.is_symlink():
        raise BagError(f'output bag directory {p} already exists; choose a new path or '
                       'remove it')
    parent = p.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise BagError(f'cannot create output bag {p}: {parent} is not a directory')
    if not os.access(parent, os.W_OK | os.X_OK):
        raise BagError(f'cannot create output bag {p}: directory {parent} is not writable')
    return p


class TopicLoss:
    """
    Per-topic message accounting of the recorder (cheap enough for every message).

    Losses are gaps in the publisher's sequence numbers (rmw's
    ``publication_sequence_number``, meaningful for a topic with one publisher), net of the
    messages received without a sequence number in between (the events executor hands
    messages over without their info; those the recorder drains itself carry it). A gap is
    therefore seen whenever a sequence-numbered message follows it, which is the case when
    the recorder falls behind (its queue then holds several messages). ``missing`` counts
    every message the publisher sent up to the last numbered one that is not in the bag
    (losses plus those sent before the recorder matched). The middleware's message-lost
    events are counted too (Fast DDS does not raise them for reliable or best-effort
    readers in our tests).
    """

    __slots__ = ('topic', 'received', 'numbered', 'first_seq', 'last_seq', 'gaps',
                 'restarts', 'qos_lost', 'max_publishers', '_pending', '_received_at_last')

    def __init__(self, topic):
        self.topic = topic
        self.received = 0
        self.numbered = 0
        self.first_seq = None
        self.last_seq = None
        self.gaps = 0
        self.restarts = 0
        self.qos_lost = 0
        self.max_publishers = 0
        self._pending = 0
        self._received_at_last = 0

    def count(self, seq):
        """Account for one received message with publisher sequence number ``seq`` (or None)."""
        self.received += 1
        if seq is None:
            self._pending += 1
            return
        self.numbered += 1
        last = self.last_seq
        if last is None:
            self.first_seq = seq
        else:
            gap = seq - last - 1 - self._pending
            if gap > 0:
                self.gaps += gap
            elif gap < 0:
                self.restarts += 1
        self._pending = 0
        self.last_seq = seq
        self._received_at_last = self.received

    def summary(self):
        """Plain dict for the bag's custom data (None where not determinable)."""
        single = self.max_publishers <= 1 and self.restarts == 0
        known = single and self.first_seq is not None
        return {
            'received': self.received,
            'numbered': self.numbered,
            'lost': self.gaps if known else None,
            'missing': self.last_seq - self._received_at_last if known else None,
            'qos_lost_events': self.qos_lost,
            'publishers': self.max_publishers,
        }


def qos_to_bag(qos):
    """Return the ``rosbags`` Qos of an rclpy ``QoSProfile`` (read by attribute, no rclpy)."""
    from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness,
                                    QosReliability, QosTime)

    def tm(d):
        return QosTime(*divmod(int(d.nanoseconds), 1_000_000_000))
    return Qos(QosHistory[qos.history.name], qos.depth, QosReliability[qos.reliability.name],
               QosDurability[qos.durability.name], tm(qos.deadline), tm(qos.lifespan),
               QosLiveliness[qos.liveliness.name], tm(qos.liveliness_lease_duration),
               qos.avoid_ros_namespace_conventions)


def header_stamp(raw):
    """Return the stamp (int ns) a JointState's or a Clock's bytes start with, or None."""
    if len(raw) < 12:
        return None
    sec, nanosec = _STAMP.unpack_from(raw, 4)
    return sec * 1_000_000_000 + nanosec


def command_stamp(raw):
    """Return the state stamp (int ns) a command's layout label names, or None."""
    try:
        _, label = decode_float64_multi_array(raw)
    except CdrError:
        return None
    return parse_stamp_tag(label) if label is not None else None


class RecordedProgress:
    """
    How far a lockstep run is in the bag: the stamp up to which every followed stream is.

    The recorder feeds it the bytes of every state, command and /clock it has written
    (`note`); the progress is the smallest of the streams' latest stamps (a state's and
    /clock's own, a command's the state its label names; an unlabelled command, or a
    stream not seen yet, does not count). `note` returns the progress whenever it has
    advanced ``every`` steps since the last one it returned (the recorder publishes it,
    and the plant's `simulation.command_watch.RecorderPace` waits for it), else None; a
    step is the shortest interval seen between two states of ``step_topic``.

    With ``every`` below the plant's lead (in steps) a report cannot stall the run: a
    waiting plant has published every stream up to its last state, so once the recorder
    has written them the progress is a whole lead ahead of the last report.
    """

    def __init__(self, streams, every, step_topic):
        """``streams`` maps topic -> stamp reader (`header_stamp` or `command_stamp`)."""
        self.streams = dict(streams)
        self.every = int(every)
        self.step_topic = step_topic
        self.step_ns = None
        self.latest = {}
        self.reported = None

    def note(self, topic, raw):
        """Account for one written message of ``topic``; return a progress to report or None."""
        stamp = self.streams[topic](raw)
        if stamp is None:
            return None
        latest = self.latest
        last = latest.get(topic)
        if last is not None and stamp <= last:
            return None
        latest[topic] = stamp
        if topic == self.step_topic and last is not None:
            step = stamp - last
            self.step_ns = step if self.step_ns is None else min(self.step_ns, step)
        progress = min(latest.values())
        if self.reported is not None and (
                self.step_ns is None or progress - self.reported < self.every * self.step_ns):
            return None
        self.reported = progress
        return progress
