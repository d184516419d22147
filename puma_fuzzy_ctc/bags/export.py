"""
Copy a bag and add what Foxglove needs to show the arm: /tf, /tf_static, robot_description.

Every message of the source bag (ours or a foreign one, MCAP or sqlite3) is copied as it is,
with its connection's type, schema and QoS, into a new MCAP bag; the states of its
``JointState`` topic, whose joint names must include the URDF's moving joints, give
``/tf`` (one message per `puma_fuzzy_ctc.bags.tf.TF_EVERY` states, stamped with theirs) and
``/tf_static``; a bag without ``robot_description`` gets the URDF (the package's, unless
given) on it, transient local, as the recorder writes it.
"""

from pathlib import Path

from puma_fuzzy_ctc.bags.recording import check_output_path
from puma_fuzzy_ctc.bags.tf import TF_EVERY, TfWriter, offered_qos
from puma_fuzzy_ctc.bags.topics import TopicChoice
from puma_fuzzy_ctc.errors import BagError
from puma_fuzzy_ctc.wire import (ROBOT_DESCRIPTION_TOPIC,
                                 ROBOT_DESCRIPTION_TYPE, TF_STATIC_TOPIC, TF_TOPIC,
                                 resolve)

__all__ = ['export_bag']

_BATCH = 5000   # states taken before the transforms are computed and written


def _string_cdr(text):
    """CDR bytes of a ``std_msgs/String``."""
    import struct
    data = text.encode() + b'\x00'
    return b'\x00\x01\x00\x00' + struct.pack('<I', len(data)) + data


def _open_reader(path):
    from rosbags.rosbag2 import Reader
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # noqa: BLE001 - rosbags raises many types
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BagError(f'cannot read bag {path}: {first}') from None
    return reader


def _custom_data(path):
    """Return the ``custom_data`` of a bag's metadata.yaml (empty without one)."""
    from puma_fuzzy_ctc.bags.storage import metadata
    if not (path / 'metadata.yaml').is_file():
        return {}
    return dict(metadata(path).get('custom_data') or {})


def export_bag(path, out, states_topic=None, urdf=None, every=TF_EVERY):
    """
    Write a copy of bag ``path`` with /tf, /tf_static and robot_description to ``out``.

    Parameters
    ----------
    path, out : path-like
        The source bag (a rosbag2 directory) and the new bag directory (must not exist).
    states_topic : str, optional
        The JointState topic (default: ``joint_states``, else the bag's only one).
    urdf : str, optional
        URDF text for the kinematics and a missing robot_description (default: the bag's
        robot_description, else the package's ``urdf/puma560.urdf``).
    every : int
        One TFMessage per this many states.

    Returns
    -------
    dict
        ``messages`` copied, ``tf`` messages written, ``states_topic``, ``out``.

    """
    from rosbags.rosbag2 import StoragePlugin, Writer

    from puma_fuzzy_ctc.bags.cdr import jazzy_typestore
    path = Path(path)
    if not path.exists():
        raise BagError(f'bag not found: {path}')
    reader = _open_reader(path)
    try:
        types = {c.topic: c.msgtype for c in reader.connections}
        if TF_TOPIC in types:
            raise BagError(f'{path} already holds {TF_TOPIC}; nothing to add')
        choice = TopicChoice(state=states_topic)
        choice(types)
        state = choice.picked['state']
        if state is None:
            raise BagError(f'{path} {choice.picked["state_problem"]}')
        out = check_output_path(out)
        ts = jazzy_typestore()
        writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        try:
            return _copy(reader, writer, ts, state, urdf, every, out)
        except BaseException:
            # no half-written bag left behind (the path was checked to be new)
            import shutil
            if writer.storage is not None:
                writer.close()
            shutil.rmtree(out, ignore_errors=True)
            raise
    finally:
        reader.close()


def _copy(reader, writer, ts, state, urdf, every, out):
    """Copy every message, feeding the states to a TfWriter; close the writer."""
    given = urdf is not None
    if not given:
        from puma_fuzzy_ctc.model.urdf import urdf_file
        urdf = urdf_file().read_text()
    tf = TfWriter(writer, ts, lambda: urdf, every)
    if given:   # a URDF given explicitly wins over the bag's robot_description
        tf.description(_string_cdr(urdf))
    # the export fails on a bad URDF (UserError) rather than writing a bag without /tf
    conns = {}
    for c in reader.connections:
        if c.id in conns:
            continue
        conns[c.id] = writer.add_connection(
            c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest,
            serialization_format=c.ext.serialization_format,
            offered_qos_profiles=list(c.ext.offered_qos_profiles))
    described = any(c.topic.endswith('/' + ROBOT_DESCRIPTION_TOPIC) for c in reader.connections)
    count = 0
    for conn, log_time, raw in reader.messages():
        if not described:
            desc = writer.add_connection(resolve(ROBOT_DESCRIPTION_TOPIC),
                                         ROBOT_DESCRIPTION_TYPE, typestore=ts,
                                         offered_qos_profiles=[offered_qos(True)])
            writer.write(desc, log_time, _string_cdr(urdf))
            described = True
        writer.write(conns[conn.id], log_time, raw)
        count += 1
        if conn.topic == state:
            tf.state(log_time, raw)
        elif conn.topic.endswith('/' + ROBOT_DESCRIPTION_TOPIC):
            tf.description(raw)
        if tf.pending >= _BATCH:
            tf.flush()
    tf.flush()
    if tf.written == 0:
        raise BagError(f'no /tf from {state}: {tf.problem or "it holds no states"}')
    # the recorder's statistics and controller parameters go along (replay and analyze
    # read them)
    for key, value in _custom_data(reader.path).items():
        writer.set_custom_data(key, str(value))
    writer.close()
    return {'messages': count, 'tf': tf.written, 'states_topic': state,
            'tf_static': TF_STATIC_TOPIC, 'out': str(out)}
