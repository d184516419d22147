"""``python -m puma_fuzzy_ctc.benchmarks.loop``: its arguments and targets, no ROS process."""

import math
import os
import time

import pytest

from puma_fuzzy_ctc.benchmarks import loop


def _no_run(args):
    raise AssertionError('the benchmark ran')


@pytest.mark.parametrize('argv, needle', [
    (['--priority', '150'], '--priority must be within 0..99'),
    (['--priority', '-1'], '--priority must be within 0..99'),
    (['--idle-spin', '-2'], '--idle-spin must be within 0..64'),
    (['--load', '1000'], '--load must be within 0..64'),
    (['--out', '/proc/self/loop.md'], 'not writable'),
    (['--json', '/proc/self/loop.json'], 'not writable'),
])
def test_bad_arguments_fail_before_any_run(monkeypatch, capsys, argv, needle):
    monkeypatch.setattr(loop, 'run', _no_run)
    with pytest.raises(SystemExit) as exc:
        loop.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert needle in err[-1]


@pytest.mark.parametrize('value, target, sense, met', [
    (0, 0, 'max', True), (1, 0, 'max', False), (99.6, 99.5, 'min', True),
    (99.4, 99.5, 'min', False), (float('nan'), 0, 'max', False),
    (float('nan'), 99.5, 'min', False),
])
def test_target_met(value, target, sense, met):
    assert loop.target_met(value, target, sense) is met


@pytest.mark.parametrize('idle, policy', [(False, os.SCHED_OTHER), (True, os.SCHED_IDLE)])
def test_background_loops_run_under_the_policy_asked_and_stop(idle, policy):
    with loop.Background(2, idle=idle) as bg:
        pids = [p.pid for p in bg.procs]
        assert len(pids) == 2
        assert [os.sched_getscheduler(pid) for pid in pids] == [policy, policy]
        time.sleep(0.2)
        assert all(p.poll() is None for p in bg.procs)
    assert not bg.procs
    for pid in pids:
        with pytest.raises(ProcessLookupError):
            os.sched_getscheduler(pid)


def test_steal_share_is_the_stolen_part_of_the_cpu_time_between_two_readings():
    assert loop.steal_share((10, 1000), (30, 1400)) == 5.0
    assert math.isnan(loop.steal_share(None, (30, 1400)))
    assert math.isnan(loop.steal_share((10, 1000), (10, 1000)))  # no time passed


def test_cpu_times_reads_proc_stat():
    with open('/proc/stat') as f:
        first = f.readline().split()
    steal, idle, total = loop.cpu_times()
    assert steal >= int(first[8]) and total >= sum(int(x) for x in first[1:9])
    assert idle >= int(first[4]) + int(first[5])
    time.sleep(0.05)
    later = loop.cpu_times()
    assert later[-1] >= total and later[0] >= steal
    assert 0.0 <= loop.steal_share((steal, total - 1), later) <= 100.0


def test_bracket_is_the_mean_of_the_pair_runs_around_a_graph_run():
    before = {'publisher_cpu_per_sim_s': 0.25, 'echo_cpu_per_sim_s': 0.20, 'rtt_p50_ms': 0.30,
              'fresh_share': 99.0}
    after = {'publisher_cpu_per_sim_s': 0.35, 'echo_cpu_per_sim_s': 0.30, 'rtt_p50_ms': 0.40,
             'fresh_share': 98.0}
    mean = loop.bracket(before, after)
    assert set(mean) == set(loop.PAIR_FIGURES)   # the figures the ratios divide by
    assert mean['publisher_cpu_per_sim_s'] == pytest.approx(0.30)
    assert mean['echo_cpu_per_sim_s'] == pytest.approx(0.25)
    assert mean['rtt_p50_ms'] == pytest.approx(0.35)
