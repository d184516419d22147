"""
The recorder writes /tf and /tf_static from the states it records (real processes).

A stand-in publisher (test/ros/_fake_run_publishers.py) publishes 1500 states at 1 kHz and no
robot_description, so the recorder takes the package's URDF. The bag must hold one /tf
message per 10 recorded states, stamped with every 10th state's stamp and logged at its log
time, with the three moving joints' transforms as robot_state_publisher names them, and one
/tf_static with the fixed joints; rosbags and the independent mcap reader both decode it.
Own ROS domain (173), localhost discovery, every process killed at the end.
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from puma_fuzzy_ctc.bags.tf import TF_EVERY
from puma_fuzzy_ctc.model.kinematics import Kinematics
from puma_fuzzy_ctc.model.urdf import urdf_file

HERE = Path(__file__).resolve().parent
FAKE = HERE / '_fake_run_publishers.py'
BIN = Path(sys.executable).parent
RECORDER = [str(BIN / 'recorder')] if (BIN / 'recorder').exists() else [
    sys.executable, '-m', 'puma_fuzzy_ctc.nodes.recorder']
DOMAIN = 173
TICKS = 1500


@pytest.fixture
def started():
    """Collect the processes the test starts; kill those still running at the end."""
    procs = []
    yield procs
    for p in procs:
        if p.poll() is None:
            p.kill()
        try:
            p.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            pass


def _start(procs, cmd):
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True)
    procs.append(p)
    return p


def _read(bag):
    """Return per topic (log time, decoded message) with rosbags."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    out = {}
    with Reader(bag) as reader:
        for conn, log_time, raw in reader.messages():
            out.setdefault(conn.topic, []).append((log_time, ts.deserialize_cdr(raw,
                                                                                conn.msgtype)))
    return out


def _stamp(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_recorded_bag_holds_tf_of_every_tenth_state(tmp_path, started):
    bag = tmp_path / 'bag'
    rec = _start(started, RECORDER + ['--ros-args', '-p', f'output:={bag}',
                                      '-p', 'controller_node:=""'])
    deadline = time.monotonic() + 60
    while not (bag / 'bag.mcap').exists():
        assert rec.poll() is None, rec.communicate()[0]
        assert time.monotonic() < deadline, 'recorder did not start'
        time.sleep(0.05)
    fake = _start(started, [sys.executable, str(FAKE), str(tmp_path / 'counts.json'),
                            str(TICKS)])
    fake.communicate(timeout=120)
    rec.send_signal(signal.SIGINT)
    log = rec.communicate(timeout=30)[0]
    assert rec.returncode == 0, log

    msgs = _read(bag)
    states = msgs['/joint_states']
    assert len(states) > TF_EVERY, 'too few states recorded to judge'
    tf = msgs['/tf']
    # one per 10 states as they arrived (the reader sorts by log time, and the recorder's
    # log times are not monotonic in arrival order: its events executor stamps the first of
    # a burst itself): each /tf is a recorded state's, same log time and stamp
    assert len(tf) == -(-len(states) // TF_EVERY)
    by_pair = {(t, _stamp(s)): s for t, s in states}
    kin = Kinematics.from_file(urdf_file())
    for log_time, tmsg in tf:
        assert [(x.header.frame_id, x.child_frame_id) for x in tmsg.transforms] == [
            ('base_link', 'link_1'), ('link_1', 'link_2'), ('link_2', 'link_3')]
        stamps = {_stamp(x) for x in tmsg.transforms}
        assert len(stamps) == 1
        state = by_pair[(log_time, stamps.pop())]
        # joint 1 turns about z: the rotation's angle is the recorded position
        rot = tmsg.transforms[0].transform.rotation
        assert abs(2 * np.arctan2(rot.z, rot.w) - state.position[0]) < 1e-12
    static = msgs['/tf_static']
    assert len(static) == 1
    assert [x.child_frame_id for x in static[0][1].transforms] == [
        j.child for j in kin.fixed]

    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(bag / 'bag.mcap', 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        n_tf = sum(1 for _ in reader.iter_decoded_messages(topics=['/tf']))
    assert n_tf == len(tf)
