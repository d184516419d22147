"""
The live view (``foxglove_view``) with real processes and a real WebSocket client.

A stand-in graph (test/ros/_view_publisher.py: 1 kHz states, diagnostics, the URDF) and the
view run in their own ROS domain (174, localhost discovery); a ``websockets`` client speaks
the SDK's subprotocol ``foxglove.sdk.v1``: the view must advertise every channel of
`VIEW_TOPICS` plus /tf and /tf_static (CDR, ros2msg schemas of the right types), and
deliver, once subscribed, joint states and /tf. The rate is judged on the server's log
times (the 8-byte timestamp of each message frame), which a loaded host cannot bunch up: at
least one message, and no more than the throttle lets through in the window (one per
1/rate_hz s, plus one). Each /tf carries the stamp of a delivered state.
"""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from puma_fuzzy_ctc.model.urdf import urdf_file
from puma_fuzzy_ctc.nodes.foxglove_view import DEFAULT_RATE_HZ, VIEW_TOPICS
from puma_fuzzy_ctc.wire import TF_STATIC_TOPIC, TF_TOPIC, TF_TYPE, TOPIC_TYPES, resolve

HERE = Path(__file__).resolve().parent
BIN = Path(sys.executable).parent
VIEW = [str(BIN / 'foxglove_view')] if (BIN / 'foxglove_view').exists() else [
    sys.executable, '-m', 'puma_fuzzy_ctc.nodes.foxglove_view']
DOMAIN = 174
WINDOW_S = 3.0
CONNECT_S = 90.0   # the view imports numpy, rosbags and the SDK: slow on a loaded host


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


def test_view_advertises_and_streams_states_and_tf(started):
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    port = _free_port()
    _start(started, [sys.executable, str(HERE / '_view_publisher.py')])
    view = _start(started, VIEW + ['--ros-args', '-p', f'port:={port}'])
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
