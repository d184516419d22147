"""
``puma-fuzzy-ctc run`` against other runs, SIGTERM and a dying controller (issue 13).

Real runs of the command line (items 2 and 7) and of `run_graph` (the launcher's side of
item 1), in domains of test/ros/harness.py's table or probed ones, with bounded waits;
every process a test starts is stopped and checked gone. A bag holds the states of one
plant exactly when its stamps lie on one 1 ms grid: two realtime plants started at different
moments stamp on two grids with an arbitrary phase between them (the plant stamps start +
k x 1 ms).
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from puma_fuzzy_ctc.bags import read_run
from puma_fuzzy_ctc.control.reference import load_scenario
from puma_fuzzy_ctc.graph.domain import PROBE_WINDOW
from puma_fuzzy_ctc.graph.launcher import run_graph, stop_process
from puma_fuzzy_ctc.wire import PLANT_STATUS


def _start_run(out, *args, env=None):
    cmd = [sys.executable, '-m', 'puma_fuzzy_ctc.cli', 'run', '--mode', 'pd', '--scenario',
           'step', '--duration', '4', '--out', str(out), *args]
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env, start_new_session=True)


def _finish(proc, timeout=120):
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        stop_process(proc)
        out, err = proc.communicate()
        pytest.fail(f'run did not end within {timeout} s: {out[-500:]} {err[-500:]}')
    return proc.returncode, out, err


def _on_one_grid(bag):
    """Return whether every state of ``bag`` is on one 1 ms grid (one plant), and how many."""
    run = read_run(bag, require=('joint_states',))
    off = np.round((run.t - run.t[0]) * 1e9) % 1_000_000
    resid = np.minimum(off, 1_000_000 - off)
    return bool(np.all(resid < 1_000)), run.t.size


def _env_without_domain():
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)
    return env


def test_a_second_run_in_the_same_domain_is_refused_and_never_mixes(tmp_path, domain_id):
    """
    Item 2: of two runs in one chosen domain 1.5 s apart, the second refuses.

    In one line naming the first's nodes; the first's bag holds one plant's states only.
    """
    a = _start_run(tmp_path / 'a', '--domain-id', str(domain_id))
    time.sleep(1.5)
    b = _start_run(tmp_path / 'b', '--domain-id', str(domain_id))
    rc_b, _, err_b = _finish(b)
    rc_a, out_a, err_a = _finish(a)
    print(f'\nsecond run: exit {rc_b}: {err_b.strip()}')
    assert rc_b == 2 and len(err_b.strip().splitlines()) == 1, err_b
    assert f'ROS domain {domain_id}' in err_b and 'another graph' in err_b
    assert rc_a == 0, err_a
    assert f'ROS domain {domain_id} (--domain-id)' in out_a
    one, n = _on_one_grid(tmp_path / 'a' / 'step_pd_realtime')
    assert one and n > 1000, n
    assert not (tmp_path / 'b' / 'step_pd_realtime').exists()


def test_two_runs_without_a_domain_take_different_free_domains(tmp_path):
    """
    Item 2, default domain: two runs 1.5 s apart each probe a free domain.

    Both finish and each bag holds its own plant's states only.
    """
    env = _env_without_domain()
    a = _start_run(tmp_path / 'a', env=env)
    time.sleep(1.5)
    b = _start_run(tmp_path / 'b', env=env)
    results = [_finish(b), _finish(a)]
    domains = []
    for (rc, out, err), name in zip(results, 'ba'):
        assert rc == 0, err
        line = [ln for ln in out.splitlines() if ln.startswith('ROS domain ')]
        assert line and 'found by probing' in line[0], out
        domains.append(int(line[0].split()[2]))
        one, n = _on_one_grid(tmp_path / name / 'step_pd_realtime')
        assert one and n > 1000, (name, n)
    print(f'\nprobed domains: {domains}')
    assert domains[0] != domains[1]


def _children(pid):
    out = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / 'stat').read_text()
            except OSError:
                continue
            if int(stat.rsplit(')', 1)[1].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid):
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rsplit(')', 1)[1].split()[0] != 'Z'


def test_sigterm_stops_every_process_with_a_message(tmp_path, domain_id):
    """Item 7: SIGTERM to a running ``run``: a message, exit 143, no process left."""
    run = _start_run(tmp_path, '--domain-id', str(domain_id), '--duration', '60')
    try:
        end = time.monotonic() + 60
        kids = []
        while len(kids) < 4 and time.monotonic() < end and run.poll() is None:
            time.sleep(0.5)
            kids = _children(run.pid)
        assert len(kids) == 4, f'node processes not started: {kids}'
        time.sleep(3.0)  # let the graph come up, whatever it reached by then
        t0 = time.monotonic()
        os.kill(run.pid, signal.SIGTERM)
        rc, _, err = _finish(run, timeout=60)
        took = time.monotonic() - t0
    finally:
        if run.poll() is None:
            stop_process(run)
    left = [k for k in kids if _alive(k)]
    print(f'\nSIGTERM: exit {rc} after {took:.1f} s: {err.strip()}')
    assert rc == 143 and 'terminated (SIGTERM)' in err, err
    assert len(err.strip().splitlines()) == 1, err
    assert not left, left


def test_a_dead_controller_is_a_fault_and_the_plant_holds_until_the_end(tmp_path, domain_id):
    """
    The launcher's side of item 1: a controller SIGKILLed 1 s into a 4 s run.

    The run goes on to its end with the plant's safe reaction and reports the fault.
    """
    killed = []

    def kill_controller(graph):
        if not killed:
            os.killpg(graph.procs['controller'].pid, signal.SIGKILL)
            killed.append(graph.plant_figures().get('sim_time_s'))

    out = run_graph(tmp_path / 'bag', 'pd', load_scenario('step'), 4.0, domain_id=domain_id,
                    monitor=kill_controller, monitor_period=1.0)
    plant = out.diagnostics[PLANT_STATUS]
    print(f'\ncontroller killed at {killed[0]} s; faults: {out.faults}; plant finished '
          f'{plant["finished"]} at {out.sim_time} s, holds {plant.get("holds")}')
    assert killed and len(out.faults) == 1 and out.faults[0].startswith('controller ')
    assert plant['finished'] == 'True' and out.sim_time == pytest.approx(4.0, abs=0.01)
    assert int(plant['holds']) > 1000


_INTRUDER = '''
import sys, time, rclpy
rclpy.init()
node = rclpy.create_node(sys.argv[1] if len(sys.argv) > 1 else 'intruder')
print('ready', flush=True)
time.sleep(60)
'''


def _wait_ready(proc, timeout=30.0):
    """Wait (bounded) until an `_INTRUDER` process has created its node."""
    import select
    ready, _, _ = select.select([proc.stdout], [], [], timeout)
    assert ready and proc.stdout.readline().strip() == 'ready', 'the intruder did not start'


def test_a_graph_that_joins_during_the_run_stops_it(tmp_path, domain_id):
    """
    Item 2, mid-run: a node of another graph appears in the run's domain.

    The run stops with one line naming it, instead of going on with a stranger around.
    """
    from puma_fuzzy_ctc.errors import LaunchError
    from puma_fuzzy_ctc.graph.launcher import ros_environment
    intruders = []

    def intrude(graph):
        if not intruders:
            intruders.append(subprocess.Popen(
                [sys.executable, '-c', _INTRUDER], env=ros_environment(domain_id),
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                start_new_session=True))

    try:
        with pytest.raises(LaunchError) as err:
            run_graph(tmp_path / 'bag', 'pd', load_scenario('step'), 20.0,
                      domain_id=domain_id, monitor=intrude, monitor_period=1.0)
    finally:
        for p in intruders:
            stop_process(p)
    print(f'\nintruder: {err.value}')
    assert 'another graph joined' in str(err.value) and '/intruder' in str(err.value)
    assert '\n' not in str(err.value)


def _missed_probe_attempt(out, domain_id, monkeypatch):
    """
    One run against a ``/controller`` already in the domain, with the launcher's probe blind.

    Return (error, seen, checked, watched): the LaunchError, the monitor's first sighting of
    the other graph, the end of `check_alone` (monotonic s, None when never) and how long
    the monitor had watched the domain when the check ended.
    """
    from puma_fuzzy_ctc.errors import LaunchError
    from puma_fuzzy_ctc.graph import launcher
    from puma_fuzzy_ctc.graph.launcher import ros_environment
    from puma_fuzzy_ctc.graph.monitor import GraphMonitor
    times = {'seen': None, 'checked': None, 'watched': None}
    foreign, check_alone = GraphMonitor._foreign, GraphMonitor.check_alone

    def watched_foreign(self, own=None):
        found = foreign(self, own)
        if found and times['seen'] is None:
            times['seen'] = time.monotonic()
        return found

    def timed_check_alone(self, source, timeout):
        try:
            return check_alone(self, source, timeout)
        finally:
            times['checked'] = time.monotonic()
            times['watched'] = times['checked'] - self._t_monitor
    monkeypatch.setattr(launcher.Graph, 'other_graph', lambda self, window=0.0: [])
    monkeypatch.setattr(GraphMonitor, '_foreign', watched_foreign)
    monkeypatch.setattr(GraphMonitor, 'check_alone', timed_check_alone)
    other = subprocess.Popen([sys.executable, '-c', _INTRUDER, 'controller'],
                             env=ros_environment(domain_id), stdout=subprocess.PIPE,
                             stderr=subprocess.DEVNULL, start_new_session=True, text=True)
    try:
        # the intruder is there before the run starts (its start took over 1 s in CI)
        _wait_ready(other)
        with pytest.raises(LaunchError) as err:
            run_graph(out, 'pd', load_scenario('step'), 2.0, domain_id=domain_id)
    finally:
        stop_process(other)
    return err.value, times['seen'], times['checked'], times['watched']


def test_a_graph_the_probe_missed_is_refused_before_any_service_call(tmp_path, domain_id,
                                                                     monkeypatch):
    """
    Item 2, slow discovery: the probe sees nothing, yet a node named like ours is there.

    Discovery of a node already in the domain takes about 2 s in one start of four here;
    a probe that misses it (made blind here) must not let the run call the other graph's
    services: before the first call (our nodes listed, the domain watched `PROBE_WINDOW`
    s in all) the second ``/controller`` refuses the run. On a loaded host discovery can
    take longer than that window (seen once in CI: the run went on and the mid-run watch
    stopped it); an attempt whose first sighting came after `check_alone` had ended says
    nothing about the check and is repeated, up to three times. A sighting before the check
    ended that did not refuse the run fails at once.
    """
    slow = []
    for attempt in range(3):
        out = tmp_path / f'bag{attempt}'
        error, seen, checked, watched = _missed_probe_attempt(out, domain_id, monkeypatch)
        assert checked is not None, f'the run never checked the domain: {error}'
        assert watched >= PROBE_WINDOW, f'the check watched the domain only {watched:.2f} s'
        if seen is not None and seen > checked:
            slow.append(round(seen - checked, 2))
            continue
        print(f'\nmissed by the probe: {error}')
        text = str(error)
        assert f'ROS domain {domain_id}' in text and 'another graph' in text, text
        assert 'during the run' not in text, f'seen before the check ended, yet: {text}'
        assert '/controller (a second one)' in text and '\n' not in text
        log = (out.parent / f'{out.name}.logs' / 'controller.log').read_text()
        assert 'configured' not in log.replace('unconfigured', ''), log
        return
    pytest.skip(f'discovery slower than the check window in 3 runs (first sighting '
                f'{slow} s after the check): the host is too slow to judge the check')
