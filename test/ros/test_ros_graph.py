"""
The ROS 2 graph with real processes: plant, controller, reference, recorder.

Every test runs in its own ROS domain with discovery limited to this host, waits with
bounded timeouts, and a fixture stops any process a test left (SIGINT, SIGTERM, SIGKILL).
Runs are short (1-1.5 s simulated) to keep the whole file near a minute or two.
"""

import itertools
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from numpy.testing import assert_allclose

from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, PLANT_STATUS
from puma_fuzzy_ctc.bags import read_run
from puma_fuzzy_ctc.control.laws import MODES
from puma_fuzzy_ctc.graph.launcher import (Graph, NodeSpec, executable_command,
                                           ros_environment, run_graph, stop_process)
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.control.reference import load_scenario
from puma_fuzzy_ctc.simulation.simulate import simulate

_IDS = itertools.count()


@pytest.fixture
def domain_id():
    """Return a domain id in 1..100, distinct from the other tests of this run."""
    return 1 + (os.getpid() * 13 + 17 * next(_IDS)) % 100


@pytest.fixture
def procs():
    """Collect the processes and graphs a test starts; stop what is left at teardown."""
    started = []
    yield started
    for item in started:
        if isinstance(item, Graph):
            item.stop(grace=5.0, term_wait=2.0)
            continue
        stop_process(item, grace=3.0, term_wait=3.0)
    for item in started:
        proc_list = item.procs.values() if isinstance(item, Graph) else [item]
        assert all(p.poll() is not None for p in proc_list), 'a process was left running'


def _children():
    """Pids of this process's live child processes (Linux /proc)."""
    me, out = os.getpid(), []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == me and fields[0] != 'Z':
            out.append(int(entry))
    return out


@pytest.fixture(autouse=True)
def no_process_left():
    """Fail a test that leaves a child process running, after stopping it."""
    before = set(_children())
    yield
    left = [pid for pid in _children() if pid not in before]
    for pid in left:
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            try:
                os.kill(pid, sig)
            except ProcessLookupError:
                break
            end = time.monotonic() + 3
            while time.monotonic() < end and pid in _children():
                time.sleep(0.05)
            if pid not in _children():
                break
        try:
            os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            pass
    assert not left, f'processes left running: {left}'


def _error_metrics(run, scenario):
    q_ref = run.reference.sample(run.t)[0]
    return tracking_metrics(run.t, run.q, q_ref)


@pytest.mark.parametrize('mode', MODES)
def test_lockstep_closes_the_loop_and_reproduces_simulate(tmp_path, domain_id, mode):
    """
    Each mode: the loop closes, and the run equals the offline simulation.

    Tolerance 1e-6 rad on every per-joint error metric: both sides run the same compiled
    controller and RK4 tick on the same float64 states, so only rounding differs.
    """
    duration = 1.0
    scenario = load_scenario('step', duration=duration)
    out = run_graph(tmp_path / 'bag', mode, scenario, duration, 'lockstep',
                    domain_id=domain_id, connect_timeout=60.0)
    assert out.returncodes and all(c == 0 for c in out.returncodes.values())
    plant = out.diagnostics[PLANT_STATUS]
    assert plant['lockstep_timeouts'] == '0' and plant['holds'] == '0'
    run = read_run(out.bag, require=('joint_states', 'commands', 'reference'))
    n = int(round(duration / 1e-3)) + 1
    assert run.t.size == n, run.warnings
    assert run.commands.shape[0] >= n - 1
    assert_allclose(run.t, np.arange(n) * 1e-3, atol=1e-12)
    sim = simulate(scenario, mode)
    ros = _error_metrics(run, scenario)
    off = tracking_metrics(sim.t, sim.q, sim.q_ref)
    for name in ('iae', 'ise', 'itae', 'rms', 'peak', 'final'):
        assert_allclose(ros[name], off[name], rtol=0, atol=1e-6, err_msg=name)
    assert_allclose(run.q, sim.q, rtol=0, atol=1e-6)


def test_realtime_run_keeps_joints_near_reference(tmp_path, domain_id):
    """
    Realtime 1 kHz on a shared 2-core machine: every joint stays near its ramp.

    Bound 0.15 rad after the first 0.2 s: the offline pd/lyapunov ramp error peaks near
    0.04 rad; the slack covers late commands (held torques) when the machine is loaded.
    """
    duration = 1.5
    scenario = load_scenario('ramp', duration=duration)
    out = run_graph(tmp_path / 'bag', 'lyapunov', scenario, duration, 'realtime',
                    domain_id=domain_id, connect_timeout=60.0)
    run = read_run(out.bag, require=('joint_states', 'commands', 'reference'))
    plant = out.diagnostics[PLANT_STATUS]
    # a late tick integrates every step that is due and publishes each state, so simulated
    # time keeps up with the wall clock (1 kHz * duration, up to the few milliseconds
    # between the end of the run and the plant taking its SIGINT) and every step has a state
    steps = int(plant['steps'])
    assert steps == pytest.approx(duration * 1000, rel=0.05)
    assert int(plant['cycles']) == steps
    assert run.t.size > 0.5 * duration * 1000
    assert run.commands.shape[0] > 0.5 * run.t.size
    e = np.abs(run.reference.sample(run.t)[0] - run.q)[run.t > 0.2]
    assert e.max(axis=0).tolist() == pytest.approx([0.0] * 3, abs=0.15)


def _run_node(name, domain_id, *ros_args, timeout=60):
    cmd = executable_command(name) + ['--ros-args', *ros_args]
    return subprocess.run(cmd, env=ros_environment(domain_id), capture_output=True,
                          text=True, timeout=timeout)


def test_invalid_mode_at_startup_fails_in_one_line(domain_id):
    res = _run_node('controller', domain_id, '-p', 'mode:=sliding')
    assert res.returncode != 0
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, res.stderr
    assert 'Traceback' not in res.stderr + res.stdout
    for mode in MODES:
        assert mode in lines[0]
    assert 'sliding' in lines[0]


class _Client:
    """A test-side rclpy node in the test's domain (parameter services, diagnostics)."""

    def __init__(self, domain_id, monkeypatch):
        import rclpy
        from rclpy.signals import SignalHandlerOptions
        monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('test_client', context=self.ctx)
        from rclpy.executors import SingleThreadedExecutor
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)

    def wait(self, future, timeout):
        end = time.monotonic() + timeout
        while not future.done():
            assert time.monotonic() < end, 'no answer in time'
            self.executor.spin_once(timeout_sec=0.05)
        return future.result()

    def close(self):
        import rclpy
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.ctx)


def test_params_file_check_knows_exactly_the_parameters_each_node_declares(
        tmp_path, domain_id, procs, monkeypatch):
    """The names `check_params_file` accepts are those the running nodes list, no more."""
    from rcl_interfaces.srv import ListParameters
    from puma_fuzzy_ctc.graph.params_file import node_parameters
    names = ('plant', 'controller', 'reference', 'recorder')
    graph = Graph([NodeSpec(n, executable_command(n),
                            {'output': str(tmp_path / 'bag')} if n == 'recorder' else {})
                   for n in names], domain_id, tmp_path)
    procs.append(graph)
    graph.start()
    client = _Client(domain_id, monkeypatch)
    declared = {}
    try:
        for name in names:
            cli = client.node.create_client(ListParameters, f'/{name}/list_parameters')
            end = time.monotonic() + 60
            while not cli.service_is_ready():
                graph.check_alive()
                assert time.monotonic() < end, f'{name} parameter services did not appear'
                client.executor.spin_once(timeout_sec=0.1)
            res = client.wait(cli.call_async(ListParameters.Request(depth=0)), 10)
            declared[name] = set(res.result.names)
    finally:
        client.close()
    graph.stop()
    assert declared == node_parameters()


def test_reference_node_takes_no_clock_under_sim_time(tmp_path, domain_id, procs,
                                                      monkeypatch):
    """Under ``use_sim_time`` the reference node takes no ``/clock``; the controller does."""
    sim = {'use_sim_time': True}
    graph = Graph([NodeSpec('reference', executable_command('reference'), sim),
                   NodeSpec('controller', executable_command('controller'), sim)],
                  domain_id, tmp_path)
    procs.append(graph)
    graph.start()
    client = _Client(domain_id, monkeypatch)

    def nodes(topic, kind):
        infos = getattr(client.node, f'get_{kind}_info_by_topic')(topic)
        return {i.node_name for i in infos}

    try:
        # the reference's /clock subscription, if any, is created before its publisher
        end = time.monotonic() + 60
        while not ('reference' in nodes('/reference/trajectory', 'publishers')
                   and 'controller' in nodes('/clock', 'subscriptions')):
            graph.check_alive()
            assert time.monotonic() < end, 'reference or controller endpoints never seen'
            client.executor.spin_once(timeout_sec=0.1)
        assert nodes('/clock', 'subscriptions') == {'controller'}
    finally:
        client.close()
    graph.stop()
    assert 'use_sim_time turned off' in (tmp_path / 'reference.log').read_text()


def test_runtime_mode_change_applied_and_invalid_refused(tmp_path, domain_id, procs,
                                                         monkeypatch):
    from diagnostic_msgs.msg import DiagnosticArray
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    graph = Graph([NodeSpec('controller', executable_command('controller'),
                            {'diagnostics_rate_hz': 20.0})], domain_id, tmp_path)
    procs.append(graph)
    graph.start()
    client = _Client(domain_id, monkeypatch)
    try:
        set_cli = client.node.create_client(SetParameters, '/controller/set_parameters')
        get_cli = client.node.create_client(GetParameters, '/controller/get_parameters')
        end = time.monotonic() + 60
        while not (set_cli.service_is_ready() and get_cli.service_is_ready()):
            graph.check_alive()
            assert time.monotonic() < end, 'controller services did not appear'
            client.executor.spin_once(timeout_sec=0.1)
        reported = []
        client.node.create_subscription(
            DiagnosticArray, '/diagnostics',
            lambda m: reported.extend(kv.value for s in m.status for kv in s.values
                                      if s.name == CONTROLLER_STATUS and kv.key == 'mode'),
            10)

        def set_mode(value):
            p = Parameter(name='mode', value=ParameterValue(
                type=ParameterType.PARAMETER_STRING, string_value=value))
            return client.wait(set_cli.call_async(SetParameters.Request(parameters=[p])),
                               10).results[0]

        def get_mode():
            res = client.wait(get_cli.call_async(GetParameters.Request(names=['mode'])), 10)
            return res.values[0].string_value

        assert get_mode() == 'lyapunov'
        ok = set_mode('pd')
        assert ok.successful, ok.reason
        assert get_mode() == 'pd'
        # the controller object itself runs pd: its diagnostics report the applied mode
        end = time.monotonic() + 10
        while not reported or reported[-1] != 'pd':
            assert time.monotonic() < end, f'diagnostics never reported pd: {reported[-3:]}'
            client.executor.spin_once(timeout_sec=0.1)
        bad = set_mode('sliding')
        assert not bad.successful
        assert 'pd, flc, lyapunov' in bad.reason and 'sliding' in bad.reason
        assert get_mode() == 'pd'
    finally:
        client.close()
    graph.stop()
    log = (tmp_path / 'controller.log').read_text()
    assert 'mode changed: lyapunov -> pd' in log


def test_run_command_writes_bag_table_and_plot_and_never_overwrites(
        tmp_path, domain_id, monkeypatch, capsys):
    """``puma-fuzzy-ctc run`` end to end (lockstep, 0.5 s); a second name is fresh."""
    from puma_fuzzy_ctc.cli import run as run_cli
    from puma_fuzzy_ctc.cli.main import main
    from puma_fuzzy_ctc.cli.run import fresh_path

    checked = []
    check = run_cli.missing_states_warning
    monkeypatch.setattr(run_cli, 'missing_states_warning',
                        lambda *a: checked.append(a) or check(*a))
    out = tmp_path / 'out'
    argv = ['run', '--mode', 'pd', '--scenario', 'step', '--duration', '0.5', '--out',
            str(out), '--clock', 'lockstep', '--domain-id', str(domain_id)]
    assert main(argv) == 0
    # the bag's states were set against the plant's own step count: all 501 are there
    assert [(n, int(float(steps))) for n, steps, *_ in checked] == [(501, 500)]
    printed = capsys.readouterr().out
    assert 'states the plant published' not in printed
    assert 'lockstep timeouts 0;' in printed and 'fresh share' not in printed
    bag = out / 'step_pd_lockstep'
    assert (bag / 'metadata.yaml').is_file() and list(bag.glob('*.mcap'))
    assert (out / 'step_pd_lockstep.png').stat().st_size > 0
    assert fresh_path(bag) == out / 'step_pd_lockstep-2'
    assert read_run(bag).t.size == 501


def test_stop_escalates_to_sigterm_and_sigkill(tmp_path, domain_id):
    """A process that ignores SIGINT gets SIGTERM; one that ignores both gets SIGKILL."""
    import sys
    stubborn = ('import signal, sys, time; signal.signal(signal.SIGINT, signal.SIG_IGN); '
                'signal.signal(signal.SIGTERM, signal.SIG_IGN if "kill" in sys.argv[1] '
                'else signal.SIG_DFL); print("ready", flush=True); time.sleep(60)')
    specs = [NodeSpec(name, [sys.executable, '-c', stubborn, name]) for name in
             ('needs_term', 'needs_kill')]
    graph = Graph(specs, domain_id, tmp_path)
    graph.start()
    end = time.monotonic() + 30
    while not all('ready' in (tmp_path / f'{s.name}.log').read_text() for s in specs):
        assert time.monotonic() < end, 'stub processes did not start'
        time.sleep(0.05)
    t0 = time.monotonic()
    codes = graph.stop(grace=0.5, term_wait=0.5, drain=0.0)
    assert codes == {'needs_term': -signal.SIGTERM, 'needs_kill': -signal.SIGKILL}
    assert time.monotonic() - t0 < 5.0


def test_lockstep_bag_holds_the_controller_state_stream(tmp_path, domain_id):
    """
    ``~/controller_state/{reference,error,output}``: decimated to 100 Hz in stamp time.

    Each message is stamped with the state it answered; error = reference - measured
    state, output = the command sent for that state (both read back from the bag).
    """
    from rosbags.highlevel import AnyReader

    from puma_fuzzy_ctc.wire import CONTROLLER_STATE_PARTS, parse_stamp_tag

    duration = 0.5
    scenario = load_scenario('step', duration=duration)
    out = run_graph(tmp_path / 'bag', 'pd', scenario, duration, 'lockstep',
                    domain_id=domain_id, connect_timeout=60.0)
    run = read_run(out.bag, require=('joint_states', 'commands', 'reference'))
    live = {}
    with AnyReader([out.bag]) as reader:
        for part in CONTROLLER_STATE_PARTS:
            conns = [c for c in reader.connections
                     if c.topic == f'/controller/controller_state/{part}']
            assert conns, f'no {part} stream in the bag'
            live[part] = {}
            for conn, _, raw in reader.messages(connections=conns):
                m = reader.deserialize(raw, conn.msgtype)
                live[part][m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = m
        cmd_conns = [c for c in reader.connections if c.topic == '/effort_controller/commands']
        sent = {}
        for conn, _, raw in reader.messages(connections=cmd_conns):
            m = reader.deserialize(raw, conn.msgtype)
            # the first per state (the shutdown's gravity hold names the last state too)
            sent.setdefault(parse_stamp_tag(m.layout.dim[0].label), m.data)
    stamps = sorted(live['error'])
    # 100 Hz in stamp time over the 501 states of 0.5 s in 1 ms steps: 0, 10, ..., 500 ms
    assert stamps == [k * 10_000_000 for k in range(51)]
    assert sorted(live['reference']) == stamps and sorted(live['output']) == stamps
    t_index = {int(round(t * 1e9)): i for i, t in enumerate(run.t)}
    for stamp in stamps:
        i = t_index[stamp]
        r = run.reference.sample(np.array([run.t[i]]))[0][0]
        err, ref = live['error'][stamp], live['reference'][stamp]
        assert list(err.name) == ['joint_1', 'joint_2', 'joint_3']
        assert_allclose(ref.position, r, rtol=0, atol=1e-12)
        assert_allclose(err.position, r - run.q[i], rtol=0, atol=1e-12)
        assert_allclose(live['output'][stamp].effort, sent[stamp], rtol=0, atol=0)
