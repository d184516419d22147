"""The burst load: spinners that take a share of every CPU, and the window's figures."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from puma_fuzzy_ctc.benchmarks import load
from puma_fuzzy_ctc.errors import UserError


def test_shares_from_two_readings():
    # (steal, idle, total) ticks: 10 of 200 stolen, 50 of 200 idle between the readings
    before, after = (5, 100, 1000), (15, 150, 1200)
    assert load.steal_share(before, after) == pytest.approx(5.0)
    assert load.busy_share(before, after) == pytest.approx(75.0)
    assert load.steal_share(after, before) != load.steal_share(after, before)   # NaN
    assert load.busy_share(None, after) != load.busy_share(None, after)


def test_cpu_times_reads_proc_stat():
    steal, idle, total = load.cpu_times()
    assert 0 <= steal <= total and 0 <= idle <= total and total > 0


@pytest.mark.parametrize('value', ['-1', '96', 'lots', None])
def test_share_out_of_range_is_one_line(value):
    with pytest.raises(UserError, match='--share must be'):
        load.check_share(value)


def test_zero_share_starts_no_spinner():
    with load.BurstLoad(0) as bl:
        assert bl._procs == []
    assert bl.report['policy'] == [] and 'load: none' in bl.summary()


def test_spinners_take_cpu_on_every_cpu_and_report_it():
    """One spinner per CPU, pinned there; each reports its policy and a CPU share it took."""
    with load.BurstLoad(30, period_ms=10, seed=3) as bl:
        pids = [p.pid for p in bl._procs]
        affinities = [os.sched_getaffinity(pid) for pid in pids]
        subprocess.run([sys.executable, '-c', 'import time; time.sleep(1.0)'], check=True)
    cpus = sorted(os.sched_getaffinity(0))
    assert sorted(next(iter(a)) for a in affinities) == cpus
    assert all(len(a) == 1 for a in affinities)
    r = bl.report
    assert r['cpus'] == cpus and r['seed'] == 3 and r['share'] == 30.0
    # root here: FIFO; elsewhere the fallback is reported, never silent
    assert set(r['policy']) <= {'fifo', 'normal'} and len(r['policy']) == len(cpus)
    # a spinner that busy-looped at all took CPU time; its exact share is the host's to
    # decide (a timing figure, reported by the command, not judged here)
    assert all(s > 0 for s in r['spinner_busy_share'])
    assert all(p.poll() is not None for p in bl._procs) or bl._procs == []


def _running(pid):
    try:
        with open(f'/proc/{pid}/stat') as f:
            return f.read().rsplit(')', 1)[1].split()[0] != 'Z'
    except OSError:
        return False


def test_spinner_stops_when_its_parent_dies():
    """No orphan keeps loading a CPU: a spinner whose parent is gone exits by itself."""
    script = ('import os, subprocess, sys\n'
              'p = subprocess.Popen([sys.executable, "-m", "puma_fuzzy_ctc.benchmarks.load", '
              '"--spin", "0", "5", "10", "0", "1", str(os.getpid())], '
              'stdout=subprocess.PIPE, text=True)\n'
              'p.stdout.readline()\n'
              'print(p.pid, flush=True)\n')
    out = subprocess.run([sys.executable, '-c', script], capture_output=True, text=True,
                         timeout=60).stdout
    pid = int(out.split()[0])
    deadline = time.monotonic() + 30     # it checks its parent once per 10 ms window
    while _running(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    alive = _running(pid)
    if alive:
        os.kill(pid, signal.SIGKILL)
    assert not alive, 'the spinner outlived its parent'


def test_load_command_runs_the_command_and_returns_its_code(tmp_path):
    out = tmp_path / 'load.json'
    res = subprocess.run([sys.executable, '-m', 'puma_fuzzy_ctc.cli', 'load', '--share', '10',
                          '--json', str(out), '--', sys.executable, '-c', 'raise SystemExit(3)'],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 3, res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith('load: 10 % of ')
    assert json.loads(out.read_text())['share'] == 10.0


@pytest.mark.parametrize('args, message', [
    (['--share', '20', '--period-ms', '0'], '--period-ms must be within'),
    (['--share', '20', '--priority', '100'], '--priority must be within'),
    (['--share', '20', '--duration', '1', '--', 'true'], 'not both'),
    (['--share', '20', '--', '/nonexistent/cmd'], "cannot run '/nonexistent/cmd'"),
])
def test_load_command_bad_input_is_one_line(args, message):
    res = subprocess.run([sys.executable, '-m', 'puma_fuzzy_ctc.cli', 'load', *args],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0], res.stderr
