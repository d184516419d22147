"""
/tf and /tf_static for bags: the CDR encoder, `TfWriter` and ``export``.

Oracles: rosbags' own CDR serializer (our bytes must be identical to what it makes of the
same message) and its deserializer, the ``mcap`` reader with ``mcap-ros2-support``'s
decoder (an independent CDR implementation), and Pinocchio for the poses the transforms
compose to (1e-9 m, 1e-9 rad: double rounding of a few products is about 1e-15).
"""

import numpy as np
import pinocchio
import pytest

from puma_fuzzy_ctc.bags.export import export_bag
from puma_fuzzy_ctc.bags.tf import TF_EVERY, encode_tf
from puma_fuzzy_ctc.errors import BagError
from puma_fuzzy_ctc.model.kinematics import quat_to_matrix
from puma_fuzzy_ctc.model.urdf import urdf_file

from _bag_writers import N, T0, expected, typestore, write_sqlite

FRAMES = [('base_link', 'link_1'), ('link_1', 'link_2'), ('a', 'a_much_longer_child_name')]


def _rosbags_tf(ts, stamp_ns, frames, xyz, quat):
    """Build and serialise the same TFMessage with rosbags."""
    t = ts.types
    msgs = []
    for (parent, child), p, r in zip(frames, xyz, quat):
        stamp = t['builtin_interfaces/msg/Time'](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9)
        header = t['std_msgs/msg/Header'](stamp=stamp, frame_id=parent)
        tr = t['geometry_msgs/msg/Transform'](
            translation=t['geometry_msgs/msg/Vector3'](x=p[0], y=p[1], z=p[2]),
            rotation=t['geometry_msgs/msg/Quaternion'](x=r[0], y=r[1], z=r[2], w=r[3]))
        msgs.append(t['geometry_msgs/msg/TransformStamped'](header=header, child_frame_id=child,
                                                            transform=tr))
    msg = t['tf2_msgs/msg/TFMessage'](transforms=msgs)
    return bytes(ts.serialize_cdr(msg, 'tf2_msgs/msg/TFMessage'))


def test_encoded_bytes_are_what_rosbags_serialises():
    ts = typestore()
    rng = np.random.default_rng(5)
    stamps = [T0, T0 + 1, 1_500_000_123]
    xyz = rng.normal(size=(3, len(FRAMES), 3))
    quat = rng.normal(size=(3, len(FRAMES), 4))
    raws = encode_tf(stamps, FRAMES, xyz, quat)
    for k, raw in enumerate(raws):
        assert raw == _rosbags_tf(ts, stamps[k], FRAMES, xyz[k], quat[k])
        msg = ts.deserialize_cdr(raw, 'tf2_msgs/msg/TFMessage')
        assert [(m.header.frame_id, m.child_frame_id) for m in msg.transforms] == FRAMES


@pytest.fixture(scope='module')
def exported(tmp_path_factory):
    base = tmp_path_factory.mktemp('export')
    src = write_sqlite(base / 'foreign')    # joints in another order, extra joints
    out = base / 'out'
    return src, out, export_bag(src, out)


def _messages(bag):
    from rosbags.rosbag2 import Reader
    ts = typestore()
    by_topic = {}
    with Reader(bag) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        for conn, log_time, raw in reader.messages():
            by_topic.setdefault(conn.topic, []).append(
                (log_time, ts.deserialize_cdr(raw, conn.msgtype)))
    return by_topic, qos


def test_export_copies_everything_and_adds_tf_every_tenth_state(exported):
    src, out, done = exported
    msgs, qos = _messages(out)
    original, _ = _messages(src)
    for topic, items in original.items():
        assert len(msgs[topic]) == len(items)
    assert done['tf'] == len(msgs['/tf']) == -(-N // TF_EVERY)
    states = original['/joint_states'][::TF_EVERY]
    for (log_t, tf), (state_log_t, state) in zip(msgs['/tf'], states):
        assert log_t == state_log_t
        for tr in tf.transforms:
            assert (tr.header.stamp.sec, tr.header.stamp.nanosec) == (
                state.header.stamp.sec, state.header.stamp.nanosec)
        assert [(t.header.frame_id, t.child_frame_id) for t in tf.transforms] == [
            ('base_link', 'link_1'), ('link_1', 'link_2'), ('link_2', 'link_3')]
    static = msgs['/tf_static']
    assert len(static) == 1
    assert [(t.header.frame_id, t.child_frame_id) for t in static[0][1].transforms] == [
        ('link_3', 'link_4'), ('link_4', 'link_5'), ('link_5', 'link_6')]
    desc = msgs['/robot_description']
    assert len(desc) == 1 and desc[0][1].data == urdf_file().read_text()
    assert qos['/robot_description'][0].durability.name == 'TRANSIENT_LOCAL'
    assert qos['/tf_static'][0].durability.name == 'TRANSIENT_LOCAL'
    assert qos['/tf'][0].durability.name == 'VOLATILE'


def _pose(trs):
    """4x4 pose of a transform message's (translation, rotation)."""
    m = np.eye(4)
    r = trs.transform.rotation
    m[:3, :3] = quat_to_matrix([r.x, r.y, r.z, r.w])
    p = trs.transform.translation
    m[:3, 3] = [p.x, p.y, p.z]
    return m


def test_exported_transforms_compose_to_pinocchio_poses(exported):
    # read with the mcap reader and mcap-ros2-support's decoder (not rosbags)
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    _, out, _ = exported
    tfs, static = [], None
    with open(next(out.glob('*.mcap')), 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(topics=['/tf', '/tf_static']):
            if channel.topic == '/tf':
                tfs.append(msg)
            else:
                static = msg
    q = expected()[0][::TF_EVERY]
    model = pinocchio.buildModelFromUrdf(str(urdf_file()))
    data = model.createData()
    tip = model.getFrameId('link_6')
    for qk, tf in zip(q, tfs):
        pose = np.eye(4)
        for trs in list(tf.transforms) + list(static.transforms):   # base_link .. link_6
            pose = pose @ _pose(trs)
        pinocchio.framesForwardKinematics(model, data, qk)
        ref = data.oMf[tip].homogeneous
        assert np.abs(pose[:3, 3] - ref[:3, 3]).max() < 1e-9
        rel = pose[:3, :3].T @ ref[:3, :3]
        assert np.linalg.norm(pinocchio.log3(rel)) < 1e-9
    assert len(tfs) == len(q)


def test_export_refuses_states_without_the_urdf_joints(tmp_path):
    src = write_sqlite(tmp_path / 'src', n=30)
    urdf = urdf_file().read_text().replace('"joint_2"', '"shoulder"')
    with pytest.raises(BagError, match='shoulder') as info:
        export_bag(src, tmp_path / 'out', urdf=urdf)
    assert '\n' not in str(info.value)
    assert not (tmp_path / 'out').exists()


def test_export_refuses_a_bag_with_tf_and_a_missing_bag(exported, tmp_path):
    _, out, _ = exported
    with pytest.raises(BagError, match='already holds /tf'):
        export_bag(out, tmp_path / 'again')
    with pytest.raises(BagError, match='not found'):
        export_bag(tmp_path / 'nothing', tmp_path / 'x')


def test_export_cli_one_line_error(tmp_path, capsys):
    from puma_fuzzy_ctc.cli.main import main
    assert main(['export', str(tmp_path / 'nothing'), '--out', str(tmp_path / 'o')]) == 2
    err = capsys.readouterr().err
    assert err.count('\n') == 1 and 'bag not found' in err


def test_export_of_our_mcap_bag_uses_its_robot_description_and_keeps_custom_data(tmp_path):
    # a bag in the recorder's format (rosbag2 MCAP) from before /tf: its robot_description
    # (here with joint_1 raised by 0.25 m) must drive the transforms, none is added, and
    # the recorder's custom_data (controller parameters, losses) goes along
    from rosbags.rosbag2 import StoragePlugin, Writer
    from puma_fuzzy_ctc.wire import RECORDER_STATS_KEY
    ts = typestore()
    t = ts.types
    urdf = urdf_file().read_text().replace('<origin xyz="0 0 0.672" rpy="0 0 0"/>',
                                           '<origin xyz="0 0 0.922" rpy="0 0 0"/>')
    assert '0.922' in urdf
    src = tmp_path / 'ours'
    with Writer(src, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        desc = w.add_connection('/robot_description', 'std_msgs/msg/String', typestore=ts)
        js = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=ts)
        w.write(desc, T0, bytes(ts.serialize_cdr(t['std_msgs/msg/String'](data=urdf),
                                                 'std_msgs/msg/String')))
        for i in range(25):
            stamp = t['builtin_interfaces/msg/Time'](sec=i, nanosec=0)
            msg = t['sensor_msgs/msg/JointState'](
                header=t['std_msgs/msg/Header'](stamp=stamp, frame_id=''),
                name=['joint_1', 'joint_2', 'joint_3'], position=np.array([0.1 * i, 0, 0]),
                velocity=np.zeros(3), effort=np.zeros(3))
            w.write(js, T0 + i, bytes(ts.serialize_cdr(msg, 'sensor_msgs/msg/JointState')))
        w.set_custom_data(RECORDER_STATS_KEY, '{"stop_signal": "SIGINT"}')
    out = tmp_path / 'out'
    assert export_bag(src, out)['tf'] == 3
    msgs, _ = _messages(out)
    assert len(msgs['/robot_description']) == 1
    for log_t, tf in msgs['/tf']:
        link_1 = tf.transforms[0]
        assert link_1.transform.translation.z == 0.922
        assert link_1.header.stamp.sec == (log_t - T0)   # states 0, 10, 20
    import yaml
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['custom_data'][RECORDER_STATS_KEY] == '{"stop_signal": "SIGINT"}'
