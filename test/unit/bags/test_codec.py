"""The one CDR codec (`puma_fuzzy_ctc.bags.codec`) against rclpy's own serialization."""

import random

import pytest
from rclpy.serialization import deserialize_message, serialize_message
from diagnostic_msgs.msg import DiagnosticArray
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from puma_fuzzy_ctc.bags import codec as cdr

_NAMES = [['joint_1', 'joint_2', 'joint_3'], [], ['a'], ['shoulder', 'épaule', 'x' * 37],
          ['j1', 'j22', 'j333', 'j4444', 'j55555', 'j666666']]


def _values(rng, n):
    return [rng.uniform(-1e3, 1e3) for _ in range(n)]


def _joint_state(rng, names, lengths, frame_id=''):
    msg = JointState(name=list(names), position=_values(rng, lengths[0]),
                     velocity=_values(rng, lengths[1]), effort=_values(rng, lengths[2]))
    msg.header.frame_id = frame_id
    msg.header.stamp.sec = rng.randrange(0, 2**31)
    msg.header.stamp.nanosec = rng.randrange(0, 10**9)
    return msg


@pytest.mark.parametrize('names', _NAMES)
@pytest.mark.parametrize('frame_id', ['', 'base_link', 'abc'])
def test_decode_joint_state_reads_what_rclpy_writes(names, frame_id):
    rng = random.Random(len(names) * 7 + len(frame_id))
    for lengths in [(len(names),) * 3, (len(names), len(names), 0), (0, 0, 0), (2, 5, 1)]:
        msg = _joint_state(rng, names, lengths, frame_id)
        view = cdr.decode_joint_state(serialize_message(msg))
        assert view.name == names
        assert list(view.position) == list(msg.position)
        assert list(view.velocity) == list(msg.velocity)
        assert list(view.effort) == list(msg.effort)
        assert (view.sec, view.nanosec) == (msg.header.stamp.sec, msg.header.stamp.nanosec)
        assert view.stamp_ns == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def test_decoded_names_are_one_list_object_while_they_do_not_change():
    rng = random.Random(1)
    a = cdr.decode_joint_state(serialize_message(_joint_state(rng, _NAMES[0], (3, 3, 3))))
    b = cdr.decode_joint_state(serialize_message(_joint_state(rng, _NAMES[0], (3, 3, 3))))
    c = cdr.decode_joint_state(serialize_message(_joint_state(rng, _NAMES[4], (6, 6, 6))))
    assert a.name is b.name and c.name == _NAMES[4]


@pytest.mark.parametrize('names', _NAMES)
def test_joint_state_encoder_writes_what_rclpy_reads(names):
    rng = random.Random(len(names))
    enc = cdr.JointStateEncoder(names)
    n = len(names)
    for _ in range(20):
        stamp = rng.randrange(0, 2**31 * 10**9)
        pos, vel, eff = _values(rng, n), _values(rng, n), _values(rng, n)
        msg = deserialize_message(enc.encode(stamp, pos, vel, eff), JointState)
        assert list(msg.name) == names and msg.header.frame_id == ''
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamp
        assert (list(msg.position), list(msg.velocity), list(msg.effort)) == (pos, vel, eff)
    assert enc.size == len(enc.encode(0, [0.0] * n, [0.0] * n, [0.0] * n))


@pytest.mark.parametrize('lengths', [(3, 3, 0), (0, 0, 3), (0, 0, 0), (3, 0, 3)])
def test_joint_state_encoder_leaves_arrays_of_length_zero_empty(lengths):
    names = _NAMES[0]
    rng = random.Random(sum(lengths))
    values = [_values(rng, k) for k in lengths]
    enc = cdr.JointStateEncoder(names, lengths)
    msg = deserialize_message(enc.encode(12_000_000_001, *values), JointState)
    assert [list(msg.position), list(msg.velocity), list(msg.effort)] == values
    assert list(msg.name) == names


@pytest.mark.parametrize('dims', [0, 1, 2, 3])
@pytest.mark.parametrize('n', [0, 1, 3, 7])
def test_decode_float64_multi_array_reads_what_rclpy_writes(dims, n):
    rng = random.Random(dims * 10 + n)
    for label in ['', 'x', 'state_stamp_ns=1797560696054238096', 'ab', 'abc', 'ünï']:
        msg = Float64MultiArray(data=_values(rng, n))
        msg.layout.dim = [MultiArrayDimension(label=label if k == 0 else 'd' * k, size=k,
                                              stride=2 * k) for k in range(dims)]
        msg.layout.data_offset = rng.randrange(0, 5)
        data, got = cdr.decode_float64_multi_array(serialize_message(msg))
        assert list(data) == list(msg.data)
        assert got == (label if dims else None)


@pytest.mark.parametrize('label', ['', 'a', 'ab', 'abc', 'abcd', 'state_stamp_ns=17975606960542'])
@pytest.mark.parametrize('n', [0, 1, 3, 4])
def test_encode_float64_multi_array_writes_what_rclpy_reads(label, n):
    rng = random.Random(n)
    data = _values(rng, n)
    msg = deserialize_message(cdr.encode_float64_multi_array(data, label), Float64MultiArray)
    assert list(msg.data) == data and msg.layout.data_offset == 0
    assert [(d.label, d.size, d.stride) for d in msg.layout.dim] == [(label, n, n)]


def test_encode_clock_writes_what_rclpy_reads():
    for stamp in (0, 1, 999_999_999, 1_000_000_000, 1797560696054238096):
        msg = deserialize_message(cdr.encode_clock(stamp), Clock)
        assert msg.clock.sec * 10**9 + msg.clock.nanosec == stamp


def test_malformed_bytes_raise_cdr_error_only():
    rng = random.Random(5)
    state = serialize_message(_joint_state(rng, _NAMES[0], (3, 3, 3)))
    msg = Float64MultiArray(data=[1.0, 2.0, 3.0])
    msg.layout.dim = [MultiArrayDimension(label='abc', size=3)]
    cmd = serialize_message(msg)
    # (bytes, decoder, where a string's length is: frame_id's, the first label's)
    for good, decode, at in ((state, cdr.decode_joint_state, 12),
                             (cmd, cdr.decode_float64_multi_array, 8)):
        for cut in range(0, len(good) - 1):   # every truncation that drops a value
            try:
                decode(good[:cut])
            except cdr.CdrError:
                continue
            # a cut inside the padding after the last value can still decode
            assert cut >= len(good) - 7, f'truncated to {cut} of {len(good)} bytes decoded'
        with pytest.raises(cdr.CdrError, match='big-endian'):
            decode(b'\x00\x00\x00\x00' + good[4:])
        with pytest.raises(cdr.CdrError):
            decode(b'')
        garbage = bytearray(good)
        garbage[at:at + 4] = (0xFFFFFFF0).to_bytes(4, 'little')   # an impossible length
        with pytest.raises(cdr.CdrError):
            decode(bytes(garbage))


def test_a_state_with_too_many_names_is_not_read_past_its_count():
    rng = random.Random(2)
    msg = _joint_state(rng, [f'j{k}' for k in range(300)], (300, 300, 300))
    view = cdr.decode_joint_state(serialize_message(msg), max_names=256)
    assert len(view.name) == 300 and view.position == view.velocity == view.effort == ()
    garbage = bytearray(serialize_message(msg))
    garbage[20:24] = (2**32 - 1).to_bytes(4, 'little')   # the name count: 4 294 967 295
    assert len(cdr.decode_joint_state(bytes(garbage), max_names=256).name) == 2**32 - 1
    full = cdr.decode_joint_state(serialize_message(msg), max_names=300)
    assert full.name == list(msg.name) and list(full.position) == list(msg.position)


@pytest.mark.parametrize('n', [0, 1, 2, 61])
def test_encode_diagnostic_array_writes_what_rclpy_reads(n):
    rng = random.Random(n)
    pairs = [('k' * rng.randrange(0, 9) + str(i), f'{rng.uniform(-9, 9):.6g}' * (i % 3))
             for i in range(n)]
    for level, name, message, hw in ((0, 'plant: timing', 't=1.000s', 'puma560_sim'),
                                     (2, 'x', '', 'puma560 /arm_2'), (1, '', 'é', '')):
        raw = cdr.encode_diagnostic_array(1797560696054238096, level, name, message, hw, pairs)
        msg = deserialize_message(raw, DiagnosticArray)
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == 1797560696054238096
        (st,) = msg.status
        assert (st.level, st.name, st.message, st.hardware_id) == (bytes((level,)), name,
                                                                   message, hw)
        assert [(kv.key, kv.value) for kv in st.values] == pairs


@pytest.mark.parametrize('names', _NAMES)
def test_layouts_locate_what_rclpy_writes(names):
    """The bag reader's column offsets (`joint_state_layout`, `multi_array_layout`)."""
    import struct
    rng = random.Random(len(names) + 11)
    for lengths in [(len(names),) * 3, (2, 0, 5)]:
        msg = _joint_state(rng, names, lengths, 'base')
        raw = serialize_message(msg)
        got, arrays, end = cdr.joint_state_layout(raw)
        assert got == names and end <= len(raw)
        expected = (msg.position, msg.velocity, msg.effort)
        for (count, data, count_at), values in zip(arrays, expected):
            assert count == len(values) == struct.unpack_from('<I', raw, count_at)[0]
            assert list(struct.unpack_from(f'<{count}d', raw, data)) == list(values)
    cmd = Float64MultiArray(data=[1.5, -2.0, 3.25])
    cmd.layout.dim = [MultiArrayDimension(label='stamp:12', size=3, stride=3)]
    raw = serialize_message(cmd)
    label, count, data, count_at = cdr.multi_array_layout(raw)
    assert (label, count) == ('stamp:12', 3)
    assert struct.unpack_from('<3d', raw, data) == (1.5, -2.0, 3.25)
    assert struct.unpack_from('<I', raw, count_at)[0] == 3
    with pytest.raises(cdr.CdrError):
        cdr.joint_state_layout(raw[:20])
