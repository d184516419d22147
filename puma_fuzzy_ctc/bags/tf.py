"""
The arm's ``/tf`` and ``/tf_static`` for a bag: what robot_state_publisher would publish.

From a URDF (`puma_fuzzy_ctc.model.kinematics`) and recorded ``JointState`` messages, every
``every``-th state gives one ``tf2_msgs/msg/TFMessage`` with each moving joint's transform
(parent link to child link, frame names the URDF's link names, stamped with the state's
stamp); the fixed joints go once to ``/tf_static``. Foxglove's 3D panel shows the arm from
these and ``robot_description``. The CDR bytes are written here, vectorised over the states
(the installed ROS wheels have no ``tf2_msgs``, so neither rclpy nor a node can make them);
the MCAP channel's ``ros2msg`` schema comes from rosbags' Jazzy type store, which has the
type. The tests decode the bytes with rosbags and with the mcap reader.

`TfWriter` adds them to an open ``rosbags`` Writer: the recorder feeds it raw states as
they arrive and it writes in batches (its flush), off the 1 kHz loop and in another process
than the plant and the controller; ``puma-fuzzy-ctc export`` feeds it a whole bag.
"""

import struct

import numpy as np

from puma_fuzzy_ctc.errors import BagError
from puma_fuzzy_ctc.model.kinematics import Kinematics
from puma_fuzzy_ctc.wire import TF_STATIC_TOPIC, TF_TOPIC, TF_TYPE

__all__ = ['TF_EVERY', 'encode_tf', 'decode_string', 'tf_frames', 'offered_qos', 'TfWriter']

#: One TFMessage per this many states: 100 Hz from the 1 kHz loop (Foxglove interpolates).
TF_EVERY = 10


def _cdr_string(text, pos):
    """CDR of a string at body offset ``pos``: (padding + length + bytes + NUL, new pos)."""
    pad = -pos % 4
    data = text.encode() + b'\x00'
    return b'\x00' * pad + struct.pack('<I', len(data)) + data, pos + pad + 4 + len(data)


def _layout(frames):
    """
    Byte layout of a TFMessage of ``frames`` [(parent, child)] (depends on names only).

    Returns the bytes with zeroed stamps and poses, and per transform the body offsets of
    its stamp and of its seven float64 (translation, rotation).
    """
    body, pos = bytearray(struct.pack('<I', len(frames))), 4
    stamps, poses = [], []
    for parent, child in frames:
        pad = -pos % 4
        body += b'\x00' * pad
        pos += pad
        stamps.append(pos)
        body += b'\x00' * 8
        pos += 8
        for name in (parent, child):
            chunk, pos = _cdr_string(name, pos)
            body += chunk
        pad = -pos % 8
        body += b'\x00' * pad
        pos += pad
        poses.append(pos)
        body += b'\x00' * 56
        pos += 56
    return bytes(body), stamps, poses


def encode_tf(stamps_ns, frames, xyz, quat):
    """
    Return the CDR bytes of N TFMessages, one per stamp.

    Parameters
    ----------
    stamps_ns : array_like of int, shape (N,)
        Header stamps, ns (every transform of message k carries stamp k).
    frames : sequence of (str, str)
        ``(parent frame, child frame)`` of each of the M transforms.
    xyz : ndarray, shape (N, M, 3)
        Translations, m.
    quat : ndarray, shape (N, M, 4)
        Rotations ``(x, y, z, w)``.

    """
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    n = stamps_ns.size
    body, stamp_at, pose_at = _layout(frames)
    header = b'\x00\x01\x00\x00'   # CDR little endian, no options
    out = np.tile(np.frombuffer(header + body, dtype=np.uint8), (n, 1))
    sec, nsec = np.divmod(stamps_ns, 1_000_000_000)
    stamp = np.stack([sec.astype('<i4').view('<u4'), nsec.astype('<u4')], axis=1)
    pose = np.concatenate([np.asarray(xyz, dtype='<f8'), np.asarray(quat, dtype='<f8')],
                          axis=2)
    for m, (s_at, p_at) in enumerate(zip(stamp_at, pose_at)):
        out[:, 4 + s_at:12 + s_at] = stamp.view(np.uint8).reshape(n, 8)
        out[:, 4 + p_at:60 + p_at] = np.ascontiguousarray(pose[:, m]).view(np.uint8)
    return [row.tobytes() for row in out]


def decode_string(raw):
    """Return the text of a CDR ``std_msgs/String`` (the robot description)."""
    raw = bytes(raw)
    if len(raw) < 8 or raw[:2] not in (b'\x00\x01', b'\x00\x00'):
        raise BagError('robot_description is not a little-endian CDR std_msgs/String')
    (size,) = struct.unpack_from('<I', raw, 4)
    return raw[8:8 + size].rstrip(b'\x00').decode('utf-8', errors='replace')


def tf_frames(kin, joints):
    """``(parent, child)`` link names of the URDF joints ``joints`` (names)."""
    by_name = {j.name: j for j in kin.joints}
    return [(by_name[n].parent, by_name[n].child) for n in joints]


def offered_qos(latched, depth=100):
    """
    Return a rosbags Qos: reliable, keep last ``depth`` (1 if ``latched``: transient local).

    tf2_ros offers /tf as reliable, volatile, depth 100 and /tf_static (like
    robot_description) as reliable, transient local, depth 1.
    """
    from types import SimpleNamespace as NS

    from puma_fuzzy_ctc.bags.recording import qos_to_bag
    zero = NS(nanoseconds=0)
    return qos_to_bag(NS(history=NS(name='KEEP_LAST'), depth=1 if latched else depth,
                         reliability=NS(name='RELIABLE'),
                         durability=NS(name='TRANSIENT_LOCAL' if latched else 'VOLATILE'),
                         deadline=zero, lifespan=zero, liveliness=NS(name='AUTOMATIC'),
                         liveliness_lease_duration=zero,
                         avoid_ros_namespace_conventions=False))


class TfWriter:
    """
    Writes ``/tf`` and ``/tf_static`` into an open ``rosbags`` Writer from raw states.

    Parameters
    ----------
    writer : rosbags.rosbag2.Writer
        Open; the two connections are added at the first `flush` that has states.
    typestore : rosbags Typestore
        Jazzy's (it has ``tf2_msgs``): the connections' schema and type hash.
    fallback_urdf : callable returning str
        The URDF used when no ``robot_description`` was given by `description` before the
        first states are flushed (the package's).
    every : int
        One TFMessage per this many states (`TF_EVERY`).

    Attributes
    ----------
    written : int
        TFMessages written to /tf.
    problem : str or None
        Why states gave no transforms (their joint names are not the URDF's), or None.

    """

    def __init__(self, writer, typestore, fallback_urdf, every=TF_EVERY):
        self._writer, self._ts, self._fallback = writer, typestore, fallback_urdf
        self.every = int(every)
        self._urdf = None
        self._kin = None
        self._conn = None
        self._pending = []
        self._seen = 0
        self.written = 0
        self.problem = None

    @property
    def pending(self):
        """States taken and not yet flushed."""
        return len(self._pending)

    def description(self, raw):
        """Take a recorded ``robot_description`` (CDR std_msgs/String) as the URDF."""
        if self._urdf is None and self._kin is None:
            self._urdf = bytes(raw)   # decoded at the flush, where errors are handled

    def disable(self, reason):
        """Write no more transforms (the URDF or the states cannot give them)."""
        self.every, self._pending, self.problem = 0, [], reason

    def _urdf_text(self):
        return decode_string(self._urdf) if self._urdf is not None else self._fallback()

    def state(self, log_time, raw):
        """Take one recorded JointState (CDR); every `every`-th is kept for the next flush."""
        if self.every > 0 and self._seen % self.every == 0:
            self._pending.append((log_time, raw))
        self._seen += 1

    def _start(self, stamp_ns, log_time):
        """Parse the URDF, add the connections and write /tf_static once."""
        self._kin = Kinematics.from_urdf(self._urdf_text())
        add = self._writer.add_connection
        self._conn = add(TF_TOPIC, TF_TYPE, typestore=self._ts,
                         offered_qos_profiles=[offered_qos(False)])
        static = self._kin.static_transforms()
        if static:
            conn = add(TF_STATIC_TOPIC, TF_TYPE, typestore=self._ts,
                       offered_qos_profiles=[offered_qos(True)])
            xyz = np.array([v[0] for v in static.values()])[None]
            quat = np.array([v[1] for v in static.values()])[None]
            raw = encode_tf([stamp_ns], tf_frames(self._kin, static), xyz, quat)[0]
            self._writer.write(conn, log_time, raw)

    def flush(self):
        """Compute and write the transforms of the states taken since the last flush."""
        from puma_fuzzy_ctc.bags.cdr import decode_joint_states
        pending, self._pending = self._pending, []
        if not pending:
            return 0
        joints = (self._kin or Kinematics.from_urdf(self._urdf_text())).moving
        stamp, log_time, arrays, ok, names = decode_joint_states(pending, joints, self._ts)
        ok &= np.all(np.isfinite(arrays[0]), axis=1)
        if not ok.any():
            self.problem = (f'the states\' joints ({", ".join(sorted(set().union(*names)))}) '
                            f'do not include the URDF\'s ({", ".join(joints)})')
            return 0
        stamp, log_time, q = stamp[ok], log_time[ok], arrays[0][ok]
        if self._kin is None:
            self._start(int(stamp[0]), int(log_time[0]))
        moving = self._kin.joint_transforms({n: q[:, k] for k, n in enumerate(joints)})
        xyz = np.stack([moving[n][0] for n in joints], axis=1)
        quat = np.stack([moving[n][1] for n in joints], axis=1)
        raws = encode_tf(stamp, tf_frames(self._kin, joints), xyz, quat)
        for t, raw in zip(log_time.tolist(), raws):
            self._writer.write(self._conn, t, raw)
        self.written += len(raws)
        return len(raws)
