"""
CDR decoding of the recorded messages, vectorised where the run's volume is.

``JointState`` and ``Float64MultiArray`` messages (thousands per second of a run) are decoded
by a numpy decoder of their little-endian CDR layout: messages are grouped by byte length,
the layout of the first of a group is located once (by the package's one codec,
`puma_fuzzy_ctc.bags.codec`, the nodes' too), every message of the group is checked to
share it, and the float64 arrays are read as columns. Messages whose layout differs go
through `deserialize` (``rosbags``), which also decodes the rare topics (trajectories,
diagnostics). rclpy pads some messages past their last field, which
``rosbags.deserialize_cdr`` rejects, so `deserialize` retries without the padding.
"""

import struct

import numpy as np

from puma_fuzzy_ctc.bags.codec import (CdrError, joint_state_layout, multi_array_layout,
                                       sequence_span, string_span)
from puma_fuzzy_ctc.control.reference import Reference
from puma_fuzzy_ctc.errors import BagError
from puma_fuzzy_ctc.wire import (COMMAND_TYPE, DIAGNOSTICS_TYPE, PARAMETER_EVENTS_TOPIC,
                                 STAMP_TAG_PREFIX, STATE_TYPE, TOPIC_TYPES, TRAJECTORY_TYPE,
                                 parse_stamp_tag)

PARAMETER_EVENT_TYPE = TOPIC_TYPES[PARAMETER_EVENTS_TOPIC]

__all__ = ['jazzy_typestore', 'deserialize', 'decode_joint_states', 'decode_commands',
           'decode_reference', 'decode_diagnostics', 'parameter_value',
           'decode_parameter_changes']

#: ``rcl_interfaces/ParameterValue.type`` -> the field holding the value.
_PARAMETER_FIELDS = {1: 'bool_value', 2: 'integer_value', 3: 'double_value', 4: 'string_value',
                     5: 'byte_array_value', 6: 'bool_array_value', 7: 'integer_array_value',
                     8: 'double_array_value', 9: 'string_array_value'}


#: Most trailing bytes `deserialize` removes to find a message's end.
_MAX_SLACK = 64


def jazzy_typestore():
    """Return the rosbags type store of ROS 2 Jazzy's messages."""
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def deserialize(raw, msgtype, typestore=None):
    """
    Deserialise CDR ``raw`` of ``msgtype`` with rosbags, tolerating rclpy's trailing bytes.

    rclpy (Fast CDR) can leave bytes after the last field: up to 7 of alignment padding
    (e.g. when a trailing array is empty), and tens of bytes of slack after messages with
    nested sequences (a ``ParameterEvent``, a ``JointTrajectory``); ``rosbags`` accepts at
    most 3. The message is retried with up to `_MAX_SLACK` bytes removed, 4 at a time: a
    parse ends where the message ends, whatever follows, so only the true length passes.
    """
    from rosbags.serde import SerdeError
    ts = typestore or jazzy_typestore()
    raw = bytes(raw)
    try:
        return ts.deserialize_cdr(raw, msgtype)
    except SerdeError as err:
        for cut in range(4, _MAX_SLACK + 1, 4):
            if len(raw) - cut < 4:
                break
            try:
                return ts.deserialize_cdr(raw[:-cut], msgtype)
            except Exception:  # noqa: BLE001 - a cut into a broken message fails any way
                continue
        raise BagError(f'cannot decode a {msgtype} message: {err}') from None


def _stack(raws, length):
    return np.frombuffer(b''.join(raws), dtype=np.uint8).reshape(len(raws), length)


def _f64_cols(a, offset, n):
    return np.ascontiguousarray(a[:, offset:offset + 8 * n]).view('<f8')


def _groups(raws):
    """Group message indices by byte length (one layout per group, checked later)."""
    lengths = np.fromiter((len(r) for r in raws), dtype=np.int64, count=len(raws))
    order = np.argsort(lengths, kind='stable')
    bounds = np.flatnonzero(np.diff(lengths[order])) + 1
    return np.split(order, bounds)


def decode_joint_states(msgs, joints, ts):
    """Decode JointState messages into stamps and (N, 3) arrays matched by name."""
    n = len(msgs)
    raws = [m[1] for m in msgs]
    log_time = np.fromiter((m[0] for m in msgs), dtype=np.int64, count=n)
    stamp = np.zeros(n, dtype=np.int64)
    out = np.full((3, n, len(joints)), np.nan)
    ok = np.zeros(n, dtype=bool)
    seen_names = set()
    slow = []
    for idx in _groups(raws):
        first = raws[idx[0]]
        if len(first) < 16 or first[:2] != b'\x00\x01':
            slow.extend(idx.tolist())
            continue
        try:
            names, arrays, _ = joint_state_layout(first)
        except CdrError:
            slow.extend(idx.tolist())
            continue
        a = _stack([raws[i] for i in idx], len(first))
        # Same names and array counts as the first message: same layout.
        same = np.all(a[:, :4] == a[0, :4], axis=1)
        name_end = arrays[0][2]     # frame_id and names: bytes 12 .. position count
        same &= np.all(a[:, 12:name_end] == a[0, 12:name_end], axis=1)
        for (_, _, cpos) in arrays:
            same &= np.all(a[:, cpos:cpos + 4] == a[0, cpos:cpos + 4], axis=1)
        slow.extend(idx[~same].tolist())
        rows = idx[same]
        a = a[same]
        seen_names.add(tuple(names))
        if not set(joints) <= set(names):
            continue
        cols = [names.index(j) for j in joints]
        secs = np.ascontiguousarray(a[:, 4:8]).view('<i4')[:, 0].astype(np.int64)
        nsec = np.ascontiguousarray(a[:, 8:12]).view('<u4')[:, 0].astype(np.int64)
        stamp[rows] = secs * 1_000_000_000 + nsec
        for k, (count, off, _) in enumerate(arrays):  # (count, data, count's offset)
            if count == len(names):      # else (malformed or empty): NaN, warned below
                out[k, rows] = _f64_cols(a, off, count)[:, cols]
        ok[rows] = True
    for i in slow:
        msg = deserialize(raws[i], STATE_TYPE, ts)
        names = list(msg.name)
        seen_names.add(tuple(names))
        if not set(joints) <= set(names):
            continue
        cols = [names.index(j) for j in joints]
        stamp[i] = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        for k, arr in enumerate((msg.position, msg.velocity, msg.effort)):
            if len(arr) == len(names):
                out[k, i] = np.asarray(arr, dtype=float)[cols]
        ok[i] = True
    return stamp, log_time, out, ok, seen_names


def decode_commands(msgs, ts):
    """Decode Float64MultiArray commands: (log times, (M, 3) torques, state stamps or -1)."""
    n = len(msgs)
    raws = [m[1] for m in msgs]
    log_time = np.fromiter((m[0] for m in msgs), dtype=np.int64, count=n)
    data = np.full((n, 3), np.nan)
    tags = np.full(n, -1, dtype=np.int64)
    slow = []
    for idx in _groups(raws):
        first = raws[idx[0]]
        if len(first) < 12 or first[:2] != b'\x00\x01':
            slow.extend(idx.tolist())
            continue
        try:
            label, count, off, cpos = multi_array_layout(first)
        except CdrError:
            slow.extend(idx.tolist())
            continue
        label = label or ''
        a = _stack([raws[i] for i in idx], len(first))
        # Labels differ per message (they name the state stamp); the count must agree and
        # the label length is implied by the equal message length and dimension count.
        same = np.all(a[:, :8] == a[0, :8], axis=1)
        same &= np.all(a[:, cpos:cpos + 4] == a[0, cpos:cpos + 4], axis=1)
        if label:
            lpos = 12
            (llen,) = struct.unpack_from('<I', first, 8)
            same &= np.all(a[:, 8:12] == a[0, 8:12], axis=1)
            labels = a[:, lpos:lpos + llen - 1]
            if label.startswith(STAMP_TAG_PREFIX):
                digits = labels[:, len(STAMP_TAG_PREFIX):]
                if digits.shape[1] and np.all((digits >= 48) & (digits <= 57)):
                    weights = 10 ** np.arange(digits.shape[1] - 1, -1, -1, dtype=np.int64)
                    tags[idx] = (digits.astype(np.int64) - 48) @ weights
        slow.extend(idx[~same].tolist())
        rows = idx[same]
        if count >= 3:
            data[rows] = _f64_cols(a[same], off, count)[:, :3]
    for i in slow:
        msg = deserialize(raws[i], COMMAND_TYPE, ts)
        vals = np.asarray(msg.data, dtype=float)
        data[i, :min(3, vals.size)] = vals[:3]
        label = msg.layout.dim[0].label if msg.layout.dim else ''
        tag = parse_stamp_tag(label)
        tags[i] = -1 if tag is None or tag < 0 else tag
    return log_time, data, tags


def _trajectory_with_slack(raw):
    """
    Decode a little-endian JointTrajectory, ignoring whatever follows its last point.

    rclpy's serialised trajectories (Fast CDR) can end in tens of bytes of slack (36 after
    a three-point trajectory here), past the 7 bytes of padding `deserialize` tolerates.
    Returns an object with the fields `decode_reference` reads.
    """
    from types import SimpleNamespace
    if len(raw) < 16 or raw[:2] != b'\x00\x01':
        raise CdrError('not little-endian CDR')
    u32 = struct.Struct('<I').unpack_from

    def string(o):                              # payload offsets, as the codec's
        start, end = string_span(raw, o)
        return bytes(raw[4 + start:4 + end]).decode(), end + 1

    def doubles(o):
        n, data, _, end = sequence_span(raw, o)
        return np.frombuffer(raw[4 + data:4 + data + 8 * n], dtype='<f8'), end

    sec, nsec = struct.unpack_from('<iI', raw, 4)
    _, o = string(8)
    o += -o & 3
    (count,) = u32(raw, 4 + o)
    names = []
    o += 4
    for _ in range(count):
        name, o = string(o)
        names.append(name)
    o += -o & 3
    (count,) = u32(raw, 4 + o)
    o += 4
    points = []
    for _ in range(count):
        arrays = []
        for _ in range(4):
            values, o = doubles(o)
            arrays.append(values)
        o += -o & 3
        t_sec, t_nsec = struct.unpack_from('<iI', raw, 4 + o)
        o += 8
        points.append(SimpleNamespace(positions=arrays[0], time_from_start=SimpleNamespace(
            sec=t_sec, nanosec=t_nsec)))
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nsec)),
                           joint_names=names, points=points)


def _trajectory(raw, ts):
    """Decode a JointTrajectory with rosbags, else with `_trajectory_fast_cdr`."""
    try:
        return deserialize(raw, TRAJECTORY_TYPE, ts)
    except BagError:
        try:
            return _trajectory_with_slack(bytes(raw))
        except (CdrError, struct.error, UnicodeDecodeError):
            pass
        raise


def decode_reference(msgs, joints, ts, warnings):
    """
    Return the last JointTrajectory of ``msgs`` as a `Reference` by name, and its stamp.

    Returns ``(None, None)`` (with a warning appended) when it is unusable.
    """
    if not msgs:
        return None, None
    msg = _trajectory(msgs[-1][1], ts)
    names = list(msg.joint_names)
    missing = [j for j in joints if j not in names]
    if missing:
        warnings.append(f'reference trajectory lacks joints {missing} (has {names}); '
                        'reference ignored')
        return None, None
    cols = [names.index(j) for j in joints]
    times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msg.points]
    pos = [[p.positions[c] for c in cols] for p in msg.points]
    if not times:
        warnings.append('reference trajectory has no points; reference ignored')
        return None, None
    stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
    try:
        return Reference(times, pos), stamp
    except ValueError as err:
        warnings.append(f'reference trajectory is not a valid reference ({err}); ignored')
        return None, None


def decode_diagnostics(topic, msgs, ts):
    """One dict per DiagnosticStatus of the DiagnosticArray messages ``msgs``."""
    out = []
    for _, raw in msgs:
        msg = deserialize(raw, DIAGNOSTICS_TYPE, ts)
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        for st in msg.status:
            level = st.level
            out.append({
                'topic': topic, 'stamp': stamp, 'name': st.name,
                'level': int.from_bytes(level, 'little') if isinstance(level, bytes)
                else int(level),
                'message': st.message, 'hardware_id': st.hardware_id,
                'values': {kv.key: kv.value for kv in st.values},
            })
    return out


def parameter_value(value):
    """
    Return the plain Python value of an ``rcl_interfaces/ParameterValue`` (None: not set).

    Works on rclpy's and on rosbags' messages (arrays become lists).
    """
    name = _PARAMETER_FIELDS.get(int(value.type))
    if name is None:
        return None
    v = getattr(value, name)
    if isinstance(v, (bool, int, float, str)):
        return v
    if hasattr(v, 'tolist'):
        return v.tolist()
    return [x if isinstance(x, (bool, int, float, str)) else int.from_bytes(x, 'little')
            for x in v]


def decode_parameter_changes(msgs, ts):
    """
    Return the changed parameters of ParameterEvent ``msgs``, and the undecodable count.

    One dict (stamp, node, name, value) per changed parameter; declarations
    (``new_parameters``) are left out: they are a node's start.
    """
    out, bad = [], 0
    for _, raw in msgs:
        try:
            msg = deserialize(raw, PARAMETER_EVENT_TYPE, ts)
        except BagError:
            bad += 1
            continue
        stamp = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec
        for p in msg.changed_parameters:
            out.append({'stamp': stamp, 'node': msg.node, 'name': p.name,
                        'value': parameter_value(p.value)})
    return out, bad
