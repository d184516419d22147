"""
The one CDR codec of the package: the loop's messages as bytes, both ways, and their layouts.

The plant and the controller take and publish ``sensor_msgs/JointState``,
``std_msgs/Float64MultiArray`` and ``rosgraph_msgs/Clock``, and publish their
``diagnostic_msgs/DiagnosticArray``, as the bytes DDS carries, not as rclpy message
objects: rclpy's conversion between the C message and its Python object cost
about 75 us a take and 70 us a publish of the loop's messages on a cold cache (measured
here, docs/benchmarks.md), three or four times per 1 ms cycle, where packing and unpacking
the bytes with `struct` costs a few microseconds; a diagnostics status of 60 key-value
pairs took 280 us to build as messages, in the thread that answers the states. The bag
reader (`puma_fuzzy_ctc.bags.cdr`) locates the layout of the first message of a group with
`joint_state_layout` / `multi_array_layout` and reads the rest as numpy columns; the
scalar decoders here and those layouts share one set of primitives (strings, float64
sequences, alignment), so nodes and bags read the bytes by one set of rules.

The format is classic CDR (XCDR1), little endian, as Fast DDS and every ROS 2 rmw write
it: a 4-byte encapsulation header (``00 01 00 00``), then the fields in order, each aligned
to its own size counted from the end of the header; a string is a uint32 length that
includes the terminating NUL, the bytes and the NUL; a sequence is a uint32 count and its
elements. The tests check every function against ``rclpy.serialization`` both ways.
Malformed bytes raise `CdrError` (never anything else), which the nodes count as a bad
message. Pure Python (`struct`): no rclpy, no numpy.
"""

import struct

__all__ = ['CdrError', 'JointStateView', 'JointStateEncoder', 'decode_joint_state',
           'decode_float64_multi_array', 'encode_float64_multi_array', 'encode_clock',
           'encode_diagnostic_array', 'joint_state_layout', 'multi_array_layout',
           'string_span', 'sequence_span']

_HEADER = b'\x00\x01\x00\x00'      # CDR, little endian
_BIG_ENDIAN = b'\x00\x00'          # CDR_BE: no rmw on a little-endian machine writes it
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_MULTI_ARRAY_HEAD = struct.Struct('<II')   # dim size, stride
_DOUBLES = {}


class CdrError(ValueError):
    """The bytes are not a well-formed little-endian CDR message of the expected type."""


def _doubles(n):
    s = _DOUBLES.get(n)
    if s is None:
        s = _DOUBLES[n] = struct.Struct(f'<{n}d')
    return s


def _check_header(buf):
    if len(buf) < 4 or buf[:2] != _HEADER[:2]:
        kind = 'big-endian CDR' if buf[:2] == _BIG_ENDIAN else 'not CDR'
        raise CdrError(f'{kind}: encapsulation header {bytes(buf[:4]).hex() or "missing"}')


def string_span(buf, o):
    """Return (start, end) of the string's characters at payload offset ``o`` (aligned)."""
    o += -o & 3
    (n,) = _U32.unpack_from(buf, 4 + o)
    start = o + 4
    if n == 0 or start + n > len(buf) - 4:
        raise CdrError(f'a string of length {n} at offset {o} does not fit')
    return start, start + n - 1


def sequence_span(buf, o):
    """
    Locate the float64 sequence at payload offset ``o``: (count, data, count's offset, end).

    Offsets are payload offsets (after the 4-byte header); ``data`` is aligned to 8 when the
    sequence is not empty.
    """
    o += -o & 3
    (n,) = _U32.unpack_from(buf, 4 + o)
    count_at = o
    o += 4
    if n:
        o += -o & 7
    if o + 8 * n > len(buf) - 4:
        raise CdrError(f'a sequence of {n} doubles at offset {o} does not fit')
    return n, o, count_at, o + 8 * n


def _double_sequence(buf, o):
    """Return (values, next offset) of the float64 sequence at payload offset ``o``."""
    n, o, _, end = sequence_span(buf, o)
    if not n:
        return (), end
    return _doubles(n).unpack_from(buf, 4 + o), end


def _names(buf, o, count):
    """Return (names, next offset) of ``count`` strings from payload offset ``o``."""
    names = []
    for _ in range(count):
        start, end = string_span(buf, o)
        names.append(bytes(buf[4 + start:4 + end]).decode('utf-8'))
        o = end + 1
    return names, o


def joint_state_layout(buf):
    """
    Locate the fields of a serialized ``JointState``: (names, arrays, end).

    ``arrays`` holds (count, data offset, count's offset) of position, velocity and effort,
    offsets counted from the start of ``buf`` (header included), as the bag reader's
    column views take them; ``end`` likewise. Raises `CdrError` if malformed.
    """
    try:
        _check_header(buf)
        _, o = string_span(buf, 8)                  # frame_id
        o += 1
        o += -o & 3
        (count,) = _U32.unpack_from(buf, 4 + o)
        names, o = _names(buf, o + 4, count)
        arrays = []
        for _ in range(3):
            n, data, count_at, o = sequence_span(buf, o)
            arrays.append((n, data + 4, count_at + 4))
    except (struct.error, UnicodeDecodeError) as exc:
        raise CdrError(f'not a well-formed JointState ({exc})') from None
    return names, arrays, o + 4


def multi_array_layout(buf):
    """
    Locate the fields of a serialized ``Float64MultiArray``: (label, count, data, count at).

    ``label`` is the first dimension's (None without a dimension); ``data`` and the count's
    offset are counted from the start of ``buf``. Raises `CdrError` if malformed.
    """
    try:
        _check_header(buf)
        (dims,) = _U32.unpack_from(buf, 4)
        o, label = 4, None
        for k in range(dims):
            start, end = string_span(buf, o)
            if k == 0:
                label = bytes(buf[4 + start:4 + end]).decode('utf-8')
            o = end + 1
            o += -o & 3
            o += 8                                  # size, stride
        o += -o & 3
        o += 4                                      # data_offset
        n, data, count_at, _ = sequence_span(buf, o)
    except (struct.error, UnicodeDecodeError) as exc:
        raise CdrError(f'not a well-formed Float64MultiArray ({exc})') from None
    return label, n, data + 4, count_at + 4


class JointStateView:
    """The fields of a ``JointState`` the loop reads: names, values, stamp (ns)."""

    __slots__ = ('sec', 'nanosec', 'name', 'position', 'velocity', 'effort')

    def __init__(self, sec, nanosec, name, position, velocity, effort):
        self.sec, self.nanosec = sec, nanosec
        self.name, self.position, self.velocity, self.effort = name, position, velocity, effort

    @property
    def stamp_ns(self):
        return self.sec * 1_000_000_000 + self.nanosec


_names_cache = {}


def decode_joint_state(buf, max_names=None):
    """
    Decode a serialized ``sensor_msgs/JointState``; return a `JointStateView`.

    The name list is decoded once per distinct byte block and the same list object is
    returned for every later message that carries the same names (a consumer that rebuilds
    an index map when the names change compares them cheaply). ``header.frame_id`` is
    skipped. A message with more than ``max_names`` names is not read further: its view's
    ``name`` is ``range(count)``, a placeholder of the right length, and it has no values
    (the consumer refuses it by its size without paying for the rest).
    """
    try:
        _check_header(buf)
        sec, nanosec = _STAMP.unpack_from(buf, 4)
        _, o = string_span(buf, 8)                 # frame_id
        o = o + 1
        o += -o & 3
        (count,) = _U32.unpack_from(buf, 4 + o)
        if max_names is not None and count > max_names:  # names: a placeholder of their count
            return JointStateView(sec, nanosec, range(count), (), (), ())
        first = o
        o += 4
        for _ in range(count):
            _, end = string_span(buf, o)
            o = end + 1
        key = bytes(buf[4 + first:4 + o])
        names = _names_cache.get(key)
        if names is None:
            names, _ = _names(buf, first + 4, count)
            if len(_names_cache) < 64:
                _names_cache[key] = names
        position, o = _double_sequence(buf, o)
        velocity, o = _double_sequence(buf, o)
        effort, o = _double_sequence(buf, o)
    except (struct.error, UnicodeDecodeError) as exc:
        raise CdrError(f'not a well-formed JointState ({exc})') from None
    return JointStateView(sec, nanosec, names, position, velocity, effort)


def _pad(o, align):
    return -o & (align - 1)


def _string_bytes(text, o):
    """Return the CDR bytes of string ``text`` at payload offset ``o`` (with the padding)."""
    raw = text.encode('utf-8') + b'\x00'
    return b'\x00' * _pad(o, 4) + _U32.pack(len(raw)) + raw


class JointStateEncoder:
    """
    Serialize ``JointState`` messages of fixed ``names`` (frame_id empty) fast.

    Everything but the stamp and the values is laid out once; `encode` packs the stamp and
    the values into one precompiled `struct` format. ``lengths``: how many positions,
    velocities and efforts every message has (default ``len(names)`` each; 0 leaves that
    array empty, as the controller_state stream does).
    """

    def __init__(self, names, lengths=None):
        self.n = n = len(names)
        self.lengths = tuple(lengths) if lengths is not None else (n, n, n)
        o = 8
        fixed = _string_bytes('', o)
        o += len(fixed)
        fixed += b'\x00' * _pad(o, 4) + _U32.pack(n)
        o += _pad(o, 4) + 4
        for name in names:
            part = _string_bytes(name, o)
            fixed += part
            o += len(part)
        fmt = f'<4siI{len(fixed)}s'
        for k in self.lengths:
            p = _pad(o, 4)
            fmt += 'x' * p + 'I'
            o += p + 4
            if k:
                p = _pad(o, 8)
                fmt += 'x' * p + f'{k}d'
                o += p + 8 * k
        self._fixed = fixed
        self._struct = struct.Struct(fmt)
        self.size = self._struct.size

    def encode(self, stamp_ns, position=(), velocity=(), effort=()):
        """Return the bytes of the state (``stamp_ns``: integer ns; values as ``lengths``)."""
        npos, nvel, neff = self.lengths
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        return self._struct.pack(_HEADER, sec, nanosec, self._fixed, npos, *position, nvel,
                                 *velocity, neff, *effort)


def decode_float64_multi_array(buf):
    """
    Decode a serialized ``std_msgs/Float64MultiArray``; return ``(data, label)``.

    ``data`` is a tuple of floats; ``label`` the first dimension's label (None without
    a dimension).
    """
    label, n, data, _ = multi_array_layout(buf)
    return (_doubles(n).unpack_from(buf, data) if n else ()), label


def encode_float64_multi_array(data, label, size=None, stride=None):
    """
    Return the bytes of a ``Float64MultiArray`` with one dimension labelled ``label``.

    ``size`` and ``stride`` default to ``len(data)``; ``data_offset`` is 0.
    """
    n = len(data)
    size = n if size is None else size
    stride = n if stride is None else stride
    head = _U32.pack(1) + _string_bytes(label, 4)
    head += b'\x00' * _pad(len(head), 4) + _MULTI_ARRAY_HEAD.pack(size, stride)
    head += _U32.pack(0) + _U32.pack(n)               # data_offset, the data's count
    return _HEADER + head + b'\x00' * _pad(len(head), 8) + _doubles(n).pack(*data)


def encode_clock(stamp_ns):
    """Return the bytes of a ``rosgraph_msgs/Clock`` at ``stamp_ns`` (integer ns)."""
    return _HEADER + _STAMP.pack(*divmod(stamp_ns, 1_000_000_000))


_string_chunks = {}
_ZEROS = (b'', b'\x00', b'\x00\x00', b'\x00\x00\x00')


def encode_diagnostic_array(stamp_ns, level, name, message, hardware_id, pairs):
    """
    Return the bytes of a ``DiagnosticArray`` with one status (frame_id empty).

    ``level`` is the status byte (0 OK, 1 WARN, 2 ERROR, 3 STALE); ``pairs`` a sequence of
    ``(key, value)`` strings.
    """
    buf = bytearray(_HEADER)
    buf += _STAMP.pack(*divmod(stamp_ns, 1_000_000_000))
    pack = _U32.pack
    cache = _string_chunks

    def string(text):                               # aligned to 4 from the payload's start
        chunk = cache.get(text)
        if chunk is None:
            raw = text.encode('utf-8')
            chunk = pack(len(raw) + 1) + raw + b'\x00'
            if len(cache) < 4096:                   # keys and most values repeat
                cache[text] = chunk
        buf.extend(_ZEROS[-len(buf) & 3])           # len(buf) - 4 is the payload offset
        buf.extend(chunk)

    string('')                                      # header.frame_id
    buf.extend(_ZEROS[-len(buf) & 3])
    buf.extend(pack(1))                             # one status
    buf.append(level)
    string(name)
    string(message)
    string(hardware_id)
    buf.extend(_ZEROS[-len(buf) & 3])
    buf.extend(pack(len(pairs)))
    for key, value in pairs:
        string(key)
        string(value)
    return bytes(buf)
