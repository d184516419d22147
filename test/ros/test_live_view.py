"""
Issue 24 with real processes: the recorder's /tf, and the live view with a WebSocket client.

Recorder: a stand-in publisher (test/ros/_fake_run_publishers.py) publishes 1500 states at
1 kHz and no robot_description, so the recorder takes the package's URDF. The bag must hold
one /tf message per 10 recorded states, each with a recorded state's stamp and log time and
the three moving joints' transforms as robot_state_publisher names them, and one
/tf_static with the fixed joints; rosbags and the independent mcap reader both decode it.

Live view: a stand-in graph (test/ros/_view_publisher.py: 1 kHz states, diagnostics, the
URDF) and ``foxglove_view``; a ``websockets`` client speaks the SDK's subprotocol
``foxglove.sdk.v1``: the view must advertise every channel of `VIEW_TOPICS` plus /tf and
/tf_static (CDR, ros2msg schemas of the right types), and deliver, once subscribed, joint
states and /tf. The rate is judged on the server's log times (the 8-byte timestamp of each
message frame), which a loaded host cannot bunch up: at least one message, and no more than
the throttle lets through in the window (one per 1/rate_hz s, plus one). Each /tf carries
the stamp of a delivered state.

Domains from this module's row of test/ros/harness.py (``domain_id``), localhost
discovery; the ``procs`` fixture stops every process at the end.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from puma_fuzzy_ctc.bags.tf import TF_EVERY
from puma_fuzzy_ctc.model.kinematics import Kinematics
from puma_fuzzy_ctc.model.urdf import urdf_file
from puma_fuzzy_ctc.nodes.foxglove_view import DEFAULT_RATE_HZ, RELAY_GRACE_S, VIEW_TOPICS
from puma_fuzzy_ctc.wire import TF_STATIC_TOPIC, TF_TOPIC, TF_TYPE, TOPIC_TYPES, resolve

HERE = Path(__file__).resolve().parent
FAKE = HERE / '_fake_run_publishers.py'
BIN = Path(sys.executable).parent


def _command(name):
    exe = BIN / name
    return [str(exe)] if exe.exists() else [sys.executable, '-m', f'puma_fuzzy_ctc.nodes.{name}']


RECORDER, VIEW = _command('recorder'), _command('foxglove_view')
TICKS = 1500
WINDOW_S = 3.0
CONNECT_S = 90.0   # the view imports numpy, rosbags and the SDK: slow on a loaded host


def _start(procs, domain, cmd):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    # own session: the procs fixture signals each process's group
    p = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                         text=True, start_new_session=True)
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


def test_recorded_bag_holds_tf_of_every_tenth_state(tmp_path, procs, domain_id):
    bag = tmp_path / 'bag'
    rec = _start(procs, domain_id,
                 RECORDER + ['--ros-args', '-p', f'output:={bag}', '-p', 'controller_node:=""'])
    deadline = time.monotonic() + 60
    while not (bag / 'bag.mcap').exists():
        assert rec.poll() is None, rec.communicate()[0]
        assert time.monotonic() < deadline, 'recorder did not start'
        time.sleep(0.05)
    fake = _start(procs, domain_id,
                  [sys.executable, str(FAKE), str(tmp_path / 'counts.json'), str(TICKS)])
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


def _free_port():
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _connect(port, view):
    from websockets.sync.client import connect
    deadline = time.monotonic() + CONNECT_S
    while True:
        try:
            return connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                           open_timeout=10)
        except OSError:
            assert view.poll() is None, view.communicate()[0]
            assert time.monotonic() < deadline, 'the view did not listen'
            time.sleep(0.2)


def _advertised(ws, wanted):
    """Read text frames until every topic of ``wanted`` is advertised; return the channels."""
    channels = {}
    deadline = time.monotonic() + 30
    while not wanted <= {c['topic'] for c in channels.values()}:
        assert time.monotonic() < deadline, f'advertised only {sorted(channels)}'
        msg = ws.recv(timeout=30)
        if isinstance(msg, str):
            data = json.loads(msg)
            if data.get('op') == 'advertise':
                channels.update({c['id']: c for c in data['channels']})
    return {c['topic']: c for c in channels.values()}


def _collect(ws, subs, until):
    """
    Return message frames per topic: (server log time ns, payload).

    Until ``until`` (monotonic), or `WINDOW_S` + 1 s after the first joint state.
    """
    got = {topic: [] for topic in subs.values()}
    while time.monotonic() < until:
        if len(got['/joint_states']) == 1:
            until = min(until, time.monotonic() + WINDOW_S + 1.0)
        try:
            msg = ws.recv(timeout=max(until - time.monotonic(), 0.01))
        except TimeoutError:
            break
        if isinstance(msg, bytes) and msg[0] == 1:   # opcode 1: message data
            sub = int.from_bytes(msg[1:5], 'little')
            got[subs[sub]].append((int.from_bytes(msg[5:13], 'little'), msg[13:]))
    return got


def _rate_bounded(frames, window_s):
    """Check the frames logged within ``window_s`` s of the first: at most the throttle's."""
    first = frames[0][0]
    within = [t for t, _ in frames if t - first <= window_s * 1e9]
    return len(within) <= window_s * DEFAULT_RATE_HZ + 1, len(within)


def test_view_advertises_and_streams_states_and_tf(procs, domain_id):
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    port = _free_port()
    _start(procs, domain_id, [sys.executable, str(HERE / '_view_publisher.py')])
    view = _start(procs, domain_id, VIEW + ['--ros-args', '-p', f'port:={port}'])
    wanted = {resolve(t) for t in VIEW_TOPICS} | {TF_TOPIC, TF_STATIC_TOPIC}
    with _connect(port, view) as ws:
        assert ws.subprotocol == 'foxglove.sdk.v1'
        channels = _advertised(ws, wanted)
        for name in VIEW_TOPICS:
            c = channels[resolve(name)]
            assert (c['encoding'], c['schemaName'], c['schemaEncoding']) == (
                'cdr', TOPIC_TYPES[name], 'ros2msg')
        assert channels[TF_TOPIC]['schemaName'] == TF_TYPE
        subs = {k: topic for k, topic in enumerate(sorted(wanted))}
        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': k, 'channelId': channels[topic]['id']} for k, topic in subs.items()]}))
        got = _collect(ws, subs, time.monotonic() + 30)   # until a state came, then a window
        states, tf = got['/joint_states'], got[TF_TOPIC]
    view.send_signal(signal.SIGINT)
    assert view.wait(timeout=30) == 0
    assert states and tf, {t: len(v) for t, v in got.items()}
    for frames in (states, tf):
        ok, count = _rate_bounded(frames, WINDOW_S)
        assert ok, f'{count} messages in {WINDOW_S} s, throttle {DEFAULT_RATE_HZ} Hz'
    state_stamps = set()
    for _, raw in states:
        msg = ts.deserialize_cdr(raw, 'sensor_msgs/msg/JointState')
        state_stamps.add((msg.header.stamp.sec, msg.header.stamp.nanosec))
    for _, raw in tf:
        msg = ts.deserialize_cdr(raw, TF_TYPE)
        assert [(x.header.frame_id, x.child_frame_id) for x in msg.transforms] == [
            ('base_link', 'link_1'), ('link_1', 'link_2'), ('link_2', 'link_3')]
        assert (msg.transforms[0].header.stamp.sec,
                msg.transforms[0].header.stamp.nanosec) in state_stamps
    desc = got['/robot_description']
    assert desc and ts.deserialize_cdr(desc[0][1], 'std_msgs/msg/String').data == (
        urdf_file().read_text())
    assert got[TF_STATIC_TOPIC] and got['/diagnostics']


def _subscriber_nodes(probe, topic):
    return {i.node_name for i in probe.node.get_subscriptions_info_by_topic(topic)}


def test_beside_a_recorder_the_view_reads_its_display_copies_not_the_1khz_streams(
        tmp_path, procs, domain_id, monkeypatch):
    """
    With a recorder running the view takes the states from its 50 Hz relay.

    The view's reader is on ``/display/joint_states`` and none of its readers is on
    ``/joint_states`` or the command topic, while the client still receives the states
    (the relay's bytes: a state the stand-in published) and /tf at the throttle's rate.
    """
    from harness import Probe
    from rosbags.typesys import Stores, get_typestore
    from puma_fuzzy_ctc.wire import COMMAND_TOPIC, DISPLAY_TOPICS
    ts = get_typestore(Stores.ROS2_JAZZY)
    port = _free_port()
    _start(procs, domain_id, RECORDER + ['--ros-args', '-p', f'output:={tmp_path / "bag"}',
                                         '-p', 'controller_node:=""'])
    _start(procs, domain_id, [sys.executable, str(HERE / '_view_publisher.py')])
    view = _start(procs, domain_id, VIEW + ['--ros-args', '-p', f'port:={port}'])
    shown = resolve(DISPLAY_TOPICS['joint_states'])
    with _connect(port, view) as ws:
        channels = _advertised(ws, {'/joint_states', TF_TOPIC})
        subs = {0: '/joint_states', 1: TF_TOPIC}
        ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
            {'id': k, 'channelId': channels[topic]['id']} for k, topic in subs.items()]}))
        got = _collect(ws, subs, time.monotonic() + 60)
        peer = Probe(domain_id, monkeypatch, listen=False)
        try:
            # the view checks the relay every second after its grace: judge after both
            peer.spin(RELAY_GRACE_S + 2.0)
            on_relay = 'foxglove_view' in _subscriber_nodes(peer, shown)
            on_streams = {t: 'foxglove_view' in _subscriber_nodes(peer, resolve(t))
                          for t in ('joint_states', COMMAND_TOPIC)}
        finally:
            peer.close()
    view.send_signal(signal.SIGINT)
    assert view.wait(timeout=30) == 0
    assert on_relay and not any(on_streams.values()), (on_relay, on_streams)
    states = got['/joint_states']
    assert states and got[TF_TOPIC]
    ok, count = _rate_bounded(states, WINDOW_S)
    assert ok, f'{count} messages in {WINDOW_S} s, throttle {DEFAULT_RATE_HZ} Hz'
    msg = ts.deserialize_cdr(states[-1][1], 'sensor_msgs/msg/JointState')
    assert list(msg.name) == ['joint_1', 'joint_2', 'joint_3'] and msg.position[1] == -0.5
