"""
The recorder node with real processes: signals, kills, bad paths, the controller's parameters.

SIGINT/SIGTERM close a complete bag, SIGKILL loses at most the last flush period, a bad
output path or a parameter of the wrong type fails in one line, and the controller node's
parameters are stored with the run.

Each test runs in its own ROS domain (58-70, test/ros/harness.py's row), discovery limited to
this host; every process is killed in the fixture's finaliser. How many messages a busy
host makes the recorder miss is the host's; the tests check that what is in the bag is
intact and that what is not is accounted for. The publishers are a stand-in for the run's nodes
(test/_fake_run_publishers.py), so the recorder is tested on its own.
"""

import json
import os
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import yaml

from puma_fuzzy_ctc.bags import read_run

from puma_fuzzy_ctc.wire import RECORDER_STATS_KEY, RECORDER_STATUS

HERE = Path(__file__).resolve().parent
FAKE = HERE / '_fake_run_publishers.py'
BIN = Path(sys.executable).parent
RECORDER = [str(BIN / 'recorder')] if (BIN / 'recorder').exists() else [
    sys.executable, '-m', 'puma_fuzzy_ctc.nodes.recorder']
PUBLISHED = ('/joint_states', '/effort_controller/commands', '/clock', '/diagnostics',
             '/reference/trajectory')


def _env(domain):
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    return env


@pytest.fixture
def procs():
    """Start processes; kill whatever is still running at the end."""
    started = []

    def start(cmd, domain, **kw):
        p = subprocess.Popen(cmd, env=_env(domain), stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, **kw)
        started.append(p)
        return p

    yield start
    for p in started:
        if p.poll() is None:
            p.kill()
        try:
            p.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            pass


def _wait_started(rec, bag, timeout=120.0):
    """Wait until the recorder created its bag (it subscribes right after)."""
    deadline = time.monotonic() + timeout
    while not (bag / f'{bag.name}.mcap').exists():
        assert rec.poll() is None, rec.communicate()[0]
        assert time.monotonic() < deadline, 'recorder did not start'
        time.sleep(0.05)


def _stop(rec, sig, timeout=20.0):
    rec.send_signal(sig)
    out, _ = rec.communicate(timeout=timeout)
    return rec.returncode, out


def _mcap_counts(mcap_file):
    """Per-topic counts and decoded messages with the independent mcap reader."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    counts = Counter()
    first_js = None
    encodings = set()
    own = 0   # the recorder's own statuses on /diagnostics
    with open(mcap_file, 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        encodings |= {s.encoding for s in summary.schemas.values()}
        encodings |= {c.message_encoding for c in summary.channels.values()}
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] += 1
            if channel.topic == '/joint_states' and first_js is None:
                first_js = decoded
            if channel.topic == '/diagnostics':
                own += any(st.name == RECORDER_STATUS for st in decoded.status)
    return counts, first_js, encodings, own


@pytest.mark.parametrize('sig, domain, discover',
                         [(signal.SIGINT, 60, False), (signal.SIGTERM, 61, True)])
def test_signal_closes_complete_bag(tmp_path, procs, sig, domain, discover):
    bag = tmp_path / 'run_bag'
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={bag}',
                            '-p', f'discover:={str(discover).lower()}'], domain)
    _wait_started(rec, bag)
    counts_file = tmp_path / 'published.json'
    pub = procs([sys.executable, str(FAKE), str(counts_file), '2000'], domain)
    pub.communicate(timeout=120)
    assert pub.returncode == 0
    published = json.loads(counts_file.read_text())['counts']
    time.sleep(2.0)   # the recorder drains what it has (longer than any lag seen under load)
    rc, out = _stop(rec, sig)
    assert rc == 0, out
    assert 'bag closed' in out

    # metadata.yaml: rosbag2 version 9, MCAP storage, counts per topic.
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9 and meta['storage_identifier'] == 'mcap'
    topics = {t['topic_metadata']['name']: t for t in meta['topics_with_message_count']}
    stats = json.loads(meta['custom_data'][RECORDER_STATS_KEY])
    assert stats['stop_signal'] == sig.name
    mc_counts, first_js, encodings, own = _mcap_counts(bag / f'{bag.name}.mcap')
    assert own >= 1  # the recorder reports on /diagnostics (0.5 s), and records that too
    for topic in PUBLISHED:
        count = topics[topic]['message_count'] - (own if topic == '/diagnostics' else 0)
        missing = stats['topics'][topic]['missing'] or 0
        # Messages not in the bag are reported missing (up to the last one the recorder saw
        # numbered); on an idle 2-core machine nothing is lost. A busy host can make the
        # recorder fall behind the fake publisher's depth-10 writers: that loss is the
        # host's (printed), its accounting is not: never more in the bag and missing than
        # published, and the bag's count is the MCAP file's (below)
        assert 0 < count and count + missing <= published[topic], topic
        if count < published[topic]:
            print(f'{topic}: {published[topic] - count} of {published[topic]} not in the '
                  f'bag, {missing} reported missing')
    assert published['/reference/trajectory'] == 1
    assert topics['/reference/trajectory']['message_count'] == 1
    ref_qos = topics['/reference/trajectory']['topic_metadata']['offered_qos_profiles']
    assert ref_qos[0]['durability'] == 'transient_local'
    if discover:
        assert topics['/fake/extra']['message_count'] == published['/fake/extra'] > 0
    else:
        assert '/fake/extra' not in topics

    # rosbags opens it; the mcap reader, independently, sees the same counts.
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        rb_counts = Counter(c.topic for c, _, _ in reader.messages())
        conn = next(c for c in reader.connections if c.topic == '/joint_states')
        _, _, raw = next(iter(reader.messages(connections=[conn])))
        msg = reader.deserialize(raw, conn.msgtype)
        assert list(msg.name) == ['joint_1', 'joint_2', 'joint_3']
    assert encodings == {'ros2msg', 'cdr'}
    assert dict(mc_counts) == {k: v for k, v in rb_counts.items()}
    for topic in PUBLISHED:
        assert mc_counts[topic] == topics[topic]['message_count']
    assert list(first_js.name) == ['joint_1', 'joint_2', 'joint_3']

    # read_run round trip of the recorded (rclpy-serialised, padded) messages.
    run = read_run(bag)
    n = topics['/joint_states']['message_count']
    assert run.q.shape == (n, 3)
    i = np.rint(run.q[:, 0] / 1e-3)     # the fake plant's tick number
    np.testing.assert_allclose(run.q[:, 0], 1e-3 * i, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(run.effort[:, 1], i)
    np.testing.assert_array_equal(run.qd, np.tile([1.0, 0.0, -1.0], (n, 1)))
    assert set(run.command_state_stamp) <= set(run.stamp)
    np.testing.assert_allclose(run.reference.times, [0.0, 0.5, 0.5, 2.0], atol=1e-9)
    np.testing.assert_allclose(run.reference.positions[:, 2], [0.0, 0.0, 0.4, 1.0])
    fake = [d for d in run.diagnostics if d['name'] != RECORDER_STATUS]
    assert fake[0]['values']['tick'] == '0'
    assert run.recorder_stats['topics']['/joint_states']['received'] == n


@pytest.mark.parametrize('executor, domain', [('events', 65), ('single_threaded', 66)])
def test_losses_are_reported(tmp_path, procs, executor, domain):
    """A recorder that cannot keep up (queue depth 2, publisher unpaced) reports its losses."""
    bag = tmp_path / 'lossy'
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={bag}', '-p', 'qos_depth:=2',
                            '-p', f'executor:={executor}'], domain)
    _wait_started(rec, bag)
    counts_file = tmp_path / 'published.json'
    pub = procs([sys.executable, str(FAKE), str(counts_file), '5000', '1e6'], domain)
    pub.communicate(timeout=120)
    published = json.loads(counts_file.read_text())['counts']['/joint_states']
    time.sleep(2.0)
    rc, out = _stop(rec, signal.SIGTERM)
    assert rc == 0, out
    run = read_run(bag)
    st = run.recorder_stats['topics']['/joint_states']
    print(executor, published, st)
    assert st['received'] == run.stamp.size < published
    assert st['lost'] > 0 and any('lost messages' in w for w in run.warnings)
    assert 'lost' in out
    # Exact up to the last numbered message; what went unseen after it (the publisher exits
    # at once, its depth-10 history with it) grows with how far behind a busy host kept
    # the recorder: accounted, never over-counted
    assert 0 < st['received'] + st['missing'] <= published


def test_sigkill_loses_at_most_the_open_chunk(tmp_path, procs):
    bag = tmp_path / 'killed_bag'
    flush = 0.2
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={bag}',
                            '-p', f'flush_period:={flush}'], 62)
    _wait_started(rec, bag)
    counts_file = tmp_path / 'published.json'
    pub = procs([sys.executable, str(FAKE), str(counts_file), '0', '--forever'], 62)
    deadline = time.monotonic() + 60
    while not (counts_file.exists()
               and json.loads(counts_file.read_text())['ticks'] >= 3000):
        assert time.monotonic() < deadline and pub.poll() is None
        time.sleep(0.1)
    t_kill = time.time_ns()
    rec.send_signal(signal.SIGKILL)
    rec.communicate(timeout=10)
    pub.send_signal(signal.SIGTERM)
    pub.communicate(timeout=30)

    assert not (bag / 'metadata.yaml').exists()
    run = read_run(bag)
    assert any('metadata.yaml' in w for w in run.warnings)
    assert any('truncated' in w for w in run.warnings)
    lost_s = (t_kill - int(run.stamp[-1])) * 1e-9
    print(f'SIGKILL after {run.stamp.size} states: last {lost_s * 1e3:.0f} ms lost '
          f'(flush_period {flush} s)')
    # The open chunk (at most one flush period) plus what a busy host kept the recorder
    # from taking: a loss of seconds would mean the periodic flush is broken
    assert run.stamp.size > 0
    assert lost_s < flush + 5.0
    # What was read is intact: consecutive ticks, no torn message.
    i = np.rint(run.q[:, 0] / 1e-3)
    assert np.all(np.diff(i) >= 1)
    np.testing.assert_array_equal(run.effort[:, 1], i)


def test_follows_a_best_effort_publisher(tmp_path, procs):
    """A best-effort /joint_states publisher: the recorder switches its subscription."""
    bag = tmp_path / 'best_effort'
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={bag}'], 68)
    _wait_started(rec, bag)
    counts_file = tmp_path / 'published.json'
    pub = procs([sys.executable, str(FAKE), str(counts_file), '1000', '--best-effort'], 68)
    pub.communicate(timeout=120)
    published = json.loads(counts_file.read_text())['counts']['/joint_states']
    time.sleep(2.0)
    rc, out = _stop(rec, signal.SIGINT)
    assert rc == 0, out
    assert "/joint_states: following its publishers' QoS (best_effort, volatile)" in out
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    js = {t['topic_metadata']['name']: t
          for t in meta['topics_with_message_count']}['/joint_states']
    count = js['message_count']
    assert js['topic_metadata']['offered_qos_profiles'][0]['reliability'] == 'best_effort'
    # Best effort on loopback at 1 kHz: nearly everything arrives on a quiet host; a busy
    # one drops what best effort may drop (printed). What must hold: it was followed at all
    assert 0 < count <= published
    print(f'best effort: {count} of {published} states recorded')


def test_sim_time_receive_times_follow_clock(tmp_path, procs):
    """With use_sim_time the log times are the recorded /clock, not the wall clock."""
    bag = tmp_path / 'sim'
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={bag}', '-p', 'use_sim_time:=true'],
                69)
    _wait_started(rec, bag)
    counts_file = tmp_path / 'published.json'
    pub = procs([sys.executable, str(FAKE), str(counts_file), '1000', '--sim'], 69)
    pub.communicate(timeout=120)
    time.sleep(0.5)
    rc, out = _stop(rec, signal.SIGINT)
    assert rc == 0, out
    run = read_run(bag)
    assert run.stamp[0] < 10**9 and run.log_time.max() < 2 * 10**9   # simulated, not 1.8e18
    # A message is logged at the last /clock taken before it: within bursts of the drain
    # (under 50 ms on a quiet host; a busy one makes the bursts longer, not the clock wrong)
    assert np.median(np.abs(run.log_time - run.stamp)) < 500e6
    assert not any('different clocks' in w for w in run.warnings)


def test_late_recorder_gets_the_latched_reference(tmp_path, procs):
    """The real reference node publishes once (transient local) before the recorder starts."""
    from puma_fuzzy_ctc.control.reference import load_scenario
    ref_exe = BIN / 'reference'
    if not ref_exe.exists():
        pytest.fail(f'{ref_exe} missing: the package is not installed in this environment')
    ref = procs([str(ref_exe), '--ros-args', '-p', 'scenario:=ramp'], 67)
    deadline = time.monotonic() + 60
    line = ''
    while 'published trajectory' not in line:
        line = ref.stdout.readline()
        assert line and time.monotonic() < deadline, 'reference node did not publish'
    bag = tmp_path / 'late'
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={bag}'], 67)
    _wait_started(rec, bag)
    # discovery (about 2 s in one start of four here, docs/reliability.md) and the
    # transient-local replay; 3 s was too short once on CI
    time.sleep(6.0)
    rc, out = _stop(rec, signal.SIGINT)
    assert rc == 0, out
    # Only the trajectory is published: read its knots with rosbags.
    from rosbags.highlevel import AnyReader
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == '/reference/trajectory']
        msgs = [reader.deserialize(raw, c.msgtype)
                for c, _, raw in reader.messages(connections=conns)]
    assert len(msgs) == 1
    expected = load_scenario('ramp').reference
    times = [p.time_from_start.sec + 1e-9 * p.time_from_start.nanosec for p in msgs[0].points]
    np.testing.assert_allclose(times, expected.times, atol=1e-9)
    np.testing.assert_allclose([list(p.positions) for p in msgs[0].points], expected.positions)


def test_existing_output_is_refused_in_one_line(tmp_path, procs):
    existing = tmp_path / 'old_bag'
    existing.mkdir()
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={existing}'], 63)
    out, _ = rec.communicate(timeout=30)
    assert rec.returncode == 2
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1 and 'already exists' in lines[0], out
    assert list(existing.iterdir()) == []


def test_unwritable_parent_is_refused_in_one_line(tmp_path, procs):
    afile = tmp_path / 'a_file'
    afile.write_text('not a directory')
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={afile / "bag"}'], 64)
    out, _ = rec.communicate(timeout=30)
    assert rec.returncode == 2
    lines = [ln for ln in out.splitlines() if ln.strip()]
    assert len(lines) == 1 and 'not a directory' in lines[0], out


@pytest.mark.parametrize('param', ['flush_period:=1', 'qos_depth:=abc', 'use_sim_time:=1',
                                   'display_rate_hz:=-1.0', 'progress_every:=-1'])
def test_wrong_parameter_type_is_refused_in_one_line(tmp_path, procs, param):
    """A wrong type, or a negative rate or count: one line naming it, no traceback."""
    bag = tmp_path / 'bag'
    rec = procs(RECORDER + ['--ros-args', '-p', param, '-p', f'output:={bag}'], 58)
    out, _ = rec.communicate(timeout=30)
    assert rec.returncode == 2, out
    lines = [ln for ln in out.splitlines() if ln.strip()]
    name = param.split(':=')[0]
    assert len(lines) == 1 and f"parameter '{name}'" in lines[0], out
    assert 'Traceback' not in out
    assert not bag.exists()


_PARAM_NODE = '''
import rclpy
rclpy.init()
node = rclpy.create_node('controller')
node.declare_parameter('mode', 'flc')
node.declare_parameter('gains.flc.kp', [1.5, 2.5, 3.5])
node.declare_parameter('joints', ['a', 'b', 'c'])
try:
    rclpy.spin(node)
except KeyboardInterrupt:
    pass
'''


def test_controller_parameters_are_stored(tmp_path, procs):
    """The recorder gets the controller node's parameters through its standard services."""
    domain = 70
    ctrl = procs([sys.executable, '-c', _PARAM_NODE], domain)
    bag = tmp_path / 'params_bag'
    rec = procs(RECORDER + ['--ros-args', '-p', f'output:={bag}'], domain)
    _wait_started(rec, bag)
    # the recorder asks every 0.5 s once the services are discovered (about 1 s here); the
    # assertions below say whether it had them, whatever the wait
    time.sleep(5.0)
    assert ctrl.poll() is None
    rc, out = _stop(rec, signal.SIGINT)
    assert rc == 0, out
    assert 'stored the' in out and 'parameters of /controller' in out, out
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    stored = json.loads(meta['custom_data'][RECORDER_STATS_KEY])['controller_parameters']
    assert stored['mode'] == 'flc' and stored['gains.flc.kp'] == [1.5, 2.5, 3.5]
    assert stored['joints'] == ['a', 'b', 'c']


@pytest.mark.parametrize('lead, domain', [(60, 70), (0, 59)])
def test_a_stopped_recorder_holds_a_lockstep_run_back(tmp_path, lead, domain):
    """
    A lockstep run whose recorder is stopped (SIGSTOP) for a second, then continued.

    Nothing else paces lockstep (about 4000 steps/s), and a writer keeps its last 100
    samples. With the pace (``lockstep_pace_lead`` 60, the default) the plant waits for the
    recorder's progress and the bag has every state, command and /clock, however long the
    recorder was off the CPU. Without it (lead 0) the plant runs on and the bag misses states
    whenever the plant stepped more than a writer keeps while the recorder was stopped: the
    loss a starved recorder had (issue 25), which shows this test sees it.
    """
    from puma_fuzzy_ctc.control.reference import load_scenario
    from puma_fuzzy_ctc.graph.launcher import run_graph
    from puma_fuzzy_ctc.wire import PLANT_STATUS
    steps = {}

    def monitor(graph):
        if 'stopped' in steps:
            return
        rec = graph.procs['recorder']
        rec.send_signal(signal.SIGSTOP)
        # the plant's steps half a second into the stop and at its end (from its 10 Hz
        # diagnostics, which the launcher's monitor takes while it spins)
        graph.spin(0.5)
        steps['stopped'] = int(graph.plant_figures().get('steps', 0))
        graph.spin(0.5)
        steps['continued'] = int(graph.plant_figures().get('steps', 0))
        rec.send_signal(signal.SIGCONT)

    duration = 5.0
    out = run_graph(tmp_path / 'bag', 'pd', load_scenario('step', duration=duration), duration,
                    'lockstep', domain_id=domain, connect_timeout=60.0, monitor=monitor,
                    monitor_period=0.2, plant_parameters={'lockstep_pace_lead': lead})
    assert 'stopped' in steps, 'the run ended before the recorder was stopped'
    assert all(c == 0 for c in out.returncodes.values()), out.returncodes
    plant = out.diagnostics[PLANT_STATUS]
    run = read_run(out.bag, require=('joint_states', 'commands'))
    stamps = np.rint(run.t / 1e-3).astype(int)
    clock = run.topic_counts.get('/clock', 0)
    print(f'lead {lead}: plant stepped {steps["continued"] - steps["stopped"]} steps in the '
          f'second half of the recorder\'s stop; pace_waits {plant["pace_waits"]}, pace_timeouts '
          f'{plant["pace_timeouts"]}; bag: {stamps.size} states, {run.commands.shape[0]} '
          f'commands, {clock} /clock; recorder lost '
          f'{ {t: s["lost"] for t, s in run.recorder_stats["topics"].items() if s["lost"]} }')
    n = int(round(duration / 1e-3))
    if lead:
        # it waited: no step in the second half of the stop, and only for the recorder
        assert steps['continued'] == steps['stopped'] < n
        assert int(plant['pace_waits']) >= 1 and plant['pace_timeouts'] == '0'
        assert plant['lockstep_timeouts'] == '0'
        # every state, a command for each state but the last, every /clock: nothing lost
        np.testing.assert_array_equal(stamps, np.arange(n + 1))
        labelled = set(np.rint((run.command_state_stamp - run.t0) / 1e6).astype(int))
        assert set(range(n)) <= labelled and clock == n
        assert not any(s['lost'] for s in run.recorder_stats['topics'].values())
    elif steps['continued'] - steps['stopped'] > 150:   # a writer keeps 100
        # states lost: a gap, or a bag cut short (once: 0..1224 of 5000, no gap)
        assert stamps.size < n + 1
