"""
The ROS 2 graph with real processes: plant, controller, reference, recorder.

Every test runs in its own ROS domain with discovery limited to this host, waits with
bounded timeouts, and a fixture stops any process a test left (SIGINT, SIGTERM, SIGKILL).
Runs are short (1-1.5 s simulated) to keep the whole file near a minute or two.
"""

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
                                           ros_environment, run_graph)
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.control.reference import load_scenario
from puma_fuzzy_ctc.simulation.simulate import simulate

from harness import Probe, lockstep_run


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
    scenario, out, run = lockstep_run(tmp_path, mode, duration, domain_id)
    n = int(round(duration / 1e-3)) + 1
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
    Realtime 1 kHz: every state on the 1 ms grid, every command paired, joints near the ramp.

    What must hold on any host (issue 25): the plant steps and publishes every step, the bag
    holds them on the 1 ms grid without a gap, every command names a state of the run and
    the plant's applied torques are finite and within the drive's limits, and the joints
    stay near the ramp. How many states the controller answered in time is the host's
    (a loaded CI answered 640 of 1501 once, the loop being right): that share is measured
    by ``bench loop`` against the bare rclpy pair, not bounded here. Bound 0.15 rad after
    the first 0.2 s: the offline pd/lyapunov ramp error peaks near 0.04 rad; the slack
    covers late commands (held torques, brake holds) on a busy host.
    """
    from puma_fuzzy_ctc.model.limits import TORQUE_LIMITS
    duration = 1.5
    scenario = load_scenario('ramp', duration=duration)
    out = run_graph(tmp_path / 'bag', 'lyapunov', scenario, duration, 'realtime',
                    domain_id=domain_id, connect_timeout=60.0)
    run = read_run(out.bag, require=('joint_states', 'commands', 'reference'))
    plant = out.diagnostics[PLANT_STATUS]
    # a late tick integrates every step that is due and publishes each state
    steps = int(plant['steps'])
    assert int(plant['cycles']) == steps and steps > 0
    grid = (run.stamp - run.stamp[0]) / 1e6
    assert_allclose(grid, np.round(grid), rtol=0, atol=1e-6)     # on the 1 ms grid
    assert np.all(np.diff(np.round(grid)) == 1), 'a gap in the recorded states'
    assert run.missing_states == 0
    assert run.t.size >= steps + 1, (run.t.size, steps)   # the initial state and each step
    # the loop closed, and no command was made up: each names a recorded state
    assert run.commands.shape[0] > 0
    assert np.isin(run.command_state_stamp, run.stamp).all()
    assert np.all(np.diff(run.command_state_stamp) >= 0)
    assert np.isfinite(run.effort).all()
    assert np.all(np.abs(run.effort) <= np.array(TORQUE_LIMITS) + 1e-9)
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
    client = Probe(domain_id, monkeypatch, listen=False)
    declared = {}
    try:
        for name in names:
            res = client.call(ListParameters, f'/{name}/list_parameters',
                              ListParameters.Request(depth=0), timeout=60.0, resend=5.0)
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
    client = Probe(domain_id, monkeypatch, listen=False)

    def nodes(topic, kind):
        infos = getattr(client.node, f'get_{kind}_info_by_topic')(topic)
        return {i.node_name for i in infos}

    try:
        # the reference's /clock subscription, if any, is created before its publisher
        client.wait_for(lambda: 'reference' in nodes('/reference/trajectory', 'publishers')
                        and 'controller' in nodes('/clock', 'subscriptions'), 60,
                        graph.check_alive, 'reference or controller endpoints')
        assert nodes('/clock', 'subscriptions') == {'controller'}
    finally:
        client.close()
    graph.stop()
    assert 'use_sim_time turned off' in (tmp_path / 'reference.log').read_text()


def test_runtime_mode_change_applied_and_invalid_refused(tmp_path, domain_id, procs,
                                                         monkeypatch):
    graph = Graph([NodeSpec('controller', executable_command('controller'),
                            {'diagnostics_rate_hz': 20.0})], domain_id, tmp_path)
    procs.append(graph)
    graph.start()
    client = Probe(domain_id, monkeypatch, listen=False)
    try:
        assert client.get_parameters('controller', 'mode') == ['lyapunov']
        ok = client.set_parameter('controller', 'mode', 'pd')
        assert ok.successful, ok.reason
        assert client.get_parameters('controller', 'mode') == ['pd']
        # the controller object itself runs pd: its diagnostics report the applied mode
        client.wait_for(lambda: client.figure(CONTROLLER_STATUS, 'mode') == 'pd', 30,
                        graph.check_alive, 'diagnostics reporting pd')
        bad = client.set_parameter('controller', 'mode', 'sliding')
        assert not bad.successful
        assert 'pd, flc, lyapunov' in bad.reason and 'sliding' in bad.reason
        assert client.get_parameters('controller', 'mode') == ['pd']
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
    # the escalation is bounded by its own waits (0.5 + 0.5 s and the kill): a stop that
    # hangs would show here; the exact time is the host's
    assert time.monotonic() - t0 < 30.0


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
