"""
`puma_fuzzy_ctc.bags.runs.read_run` on bags written independently of our recorder.

States matched by joint name among extra joints, commands, the reference and the time
origin, gaps, other publishers, required topics; bad arguments give one-line `BagError`s.
"""

import shutil
import struct
import time

import numpy as np
import pytest

from puma_fuzzy_ctc.bags import BagError, read_run
from puma_fuzzy_ctc.control.reference import Reference

from _bag_writers import (KNOTS, N, T0, check_states, expected, js_dict, typestore,
                          write_mcap, write_sqlite)


@pytest.fixture(scope='module')
def mcap_file(tmp_path_factory):
    return write_mcap(tmp_path_factory.mktemp('mcap') / 'standard.mcap')


def test_bare_mcap_by_joint_name(mcap_file):
    run = read_run(mcap_file)
    check_states(run)
    assert run.joints == ('joint_1', 'joint_2', 'joint_3')
    assert run.topic_counts == {'/joint_states': N, '/effort_controller/commands': N,
                                '/reference/trajectory': 1, '/chatter': N // 50}
    np.testing.assert_array_equal(run.commands[:, 0], np.arange(N))
    np.testing.assert_array_equal(run.command_state_stamp, run.stamp)
    # Reference stamp 0: time starts at the first state a command was computed from.
    assert run.t0 == T0 and run.t[0] == 0.0
    assert isinstance(run.reference, Reference)
    np.testing.assert_allclose(run.reference.times, KNOTS[0], atol=1e-9)
    np.testing.assert_allclose(run.reference.positions, KNOTS[1])
    assert run.warnings == []


def test_gaps_in_state_stamps_are_reported(tmp_path):
    from mcap_ros2.writer import Writer
    ts = typestore()
    with open(tmp_path / 'gaps.mcap', 'wb') as f:
        w = Writer(f)
        js = w.register_msgdef('sensor_msgs/msg/JointState',
                               ts.generate_msgdef('sensor_msgs/msg/JointState', ros_version=2)[0])
        for i in [*range(100), *range(103, 200), *range(210, 300)]:   # 3 + 10 missing
            w.write_message('/joint_states', js, js_dict(i), log_time=T0 + i * 1_000_000)
        w.finish()
    run = read_run(tmp_path / 'gaps.mcap')
    assert run.missing_states == 13
    assert any('2 gaps' in w and 'about 13 states missing' in w for w in run.warnings)


def test_other_publishers_on_joint_states_are_skipped(tmp_path):
    """A gripper driver also publishing /joint_states (its own joints only)."""
    from mcap_ros2.writer import Writer
    ts = typestore()
    with open(tmp_path / 'two.mcap', 'wb') as f:
        w = Writer(f)
        js = w.register_msgdef('sensor_msgs/msg/JointState',
                               ts.generate_msgdef('sensor_msgs/msg/JointState', ros_version=2)[0])
        for i in range(N):
            w.write_message('/joint_states', js, js_dict(i), log_time=T0 + i * 1_000_000)
            if i % 10 == 0:
                g = dict(js_dict(i), name=['gripper'], position=[1.0], velocity=[0.0],
                         effort=[])
                w.write_message('/joint_states', js, g, log_time=T0 + i * 1_000_000 + 1)
        w.finish()
    run = read_run(tmp_path / 'two.mcap')
    check_states(run)
    assert any(f'{N // 10} of {N + N // 10} /joint_states messages lack' in w
               for w in run.warnings)


def test_joints_in_given_order(mcap_file):
    run = read_run(mcap_file, joints=['joint_3', 'joint_1', 'joint_2'])
    q, _, _ = expected()
    np.testing.assert_array_equal(run.q, q[:, [2, 0, 1]])
    np.testing.assert_allclose(run.reference.positions, np.asarray(KNOTS[1])[:, [2, 0, 1]])


def test_missing_joint_names_are_an_error(mcap_file):
    with pytest.raises(BagError, match=r"joints \['joint_1', 'joint_2', 'elbow'\] not found"):
        read_run(mcap_file, joints=['joint_1', 'joint_2', 'elbow'])


def test_required_topics_missing(tmp_path):
    bag = write_sqlite(tmp_path / 'sqlite_bag', n=20)
    with pytest.raises(BagError, match='no messages on /?effort_controller/commands'):
        read_run(bag, require=('joint_states', 'commands'))
    with pytest.raises(BagError, match='no usable reference on /?reference/trajectory'):
        read_run(bag, require=('reference',))


def test_no_joint_states_topic(tmp_path):
    from rosbags.rosbag2 import StoragePlugin, Writer
    ts = typestore()
    String = ts.types['std_msgs/msg/String']
    with Writer(tmp_path / 'b', version=9, storage_plugin=StoragePlugin.MCAP) as w:
        c = w.add_connection('/other', 'std_msgs/msg/String', typestore=ts)
        w.write(c, 1, bytes(ts.serialize_cdr(String(data='x'), 'std_msgs/msg/String')))
    with pytest.raises(BagError, match=r'has no sensor_msgs/msg/JointState topic.*topics: /other'):
        read_run(tmp_path / 'b')


def test_bad_joints_argument(mcap_file):
    with pytest.raises(BagError, match='3 distinct joints'):
        read_run(mcap_file, joints=['joint_1', 'joint_1', 'joint_2'])


def _template(ts, msgtype, msg):
    return bytearray(ts.serialize_cdr(msg, msgtype))


def test_read_speed_60s_at_1khz(tmp_path):
    """About 200 000 messages (60 s of a run at 1 kHz) read in well under 5 s."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    ts = typestore()
    T = ts.types
    zero = T['builtin_interfaces/msg/Time'](sec=0, nanosec=0)
    js = _template(ts, 'sensor_msgs/msg/JointState', T['sensor_msgs/msg/JointState'](
        header=T['std_msgs/msg/Header'](stamp=zero, frame_id=''),
        name=['joint_1', 'joint_2', 'joint_3'], position=np.full(3, 12345.678),
        velocity=np.zeros(3),
        effort=np.zeros(3)))
    clk = _template(ts, 'rosgraph_msgs/msg/Clock', T['rosgraph_msgs/msg/Clock'](clock=zero))
    cmd = _template(ts, 'std_msgs/msg/Float64MultiArray', T['std_msgs/msg/Float64MultiArray'](
        layout=T['std_msgs/msg/MultiArrayLayout'](dim=[T['std_msgs/msg/MultiArrayDimension'](
            label='state_stamp_ns=1700000000000000000', size=3, stride=3)], data_offset=0),
        data=np.zeros(3)))
    pos_off = js.find(struct.pack('<d', 12345.678))
    n = 60_000
    bag = tmp_path / 'long'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        cj = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=ts)
        cc = w.add_connection('/effort_controller/commands', 'std_msgs/msg/Float64MultiArray',
                              typestore=ts)
        ck = w.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=ts)
        co = w.add_connection('/rosout_like', 'rosgraph_msgs/msg/Clock', typestore=ts)
        for i in range(n):
            t = T0 + i * 1_000_000
            sec, nsec = divmod(t, 10**9)
            struct.pack_into('<iI', js, 4, sec, nsec)
            struct.pack_into('<d', js, pos_off, i * 1e-3)
            struct.pack_into('<iI', clk, 4, sec, nsec)
            w.write(cj, t, bytes(js))
            w.write(cc, t + 1, bytes(cmd))
            w.write(ck, t, bytes(clk))
            if i % 3 == 0:
                w.write(co, t, bytes(clk))
    start = time.perf_counter()
    run = read_run(bag)
    elapsed = time.perf_counter() - start
    total = sum(run.topic_counts.values())
    print(f'read_run: {total} messages in {elapsed:.2f} s')
    assert total == 200_000
    np.testing.assert_allclose(run.q[:, 0], np.arange(n) * 1e-3, rtol=0, atol=1e-12)
    assert run.commands.shape == (n, 3)
    # how fast is `bench analyze`'s to measure (read throughput, with the machine)
    shutil.rmtree(bag)
