"""
``bench loop`` runs end to end and reports what issue 12 asks for (no speed assertions).

A short run (2 s realtime, 1 s lockstep, 1 s bare pair) of the real benchmark: the report
has the four ratios, the default-settings and normal-scheduling realtime runs with their
bag checks (stamp gaps, fresh share), the pair's (normal and under FIFO, with the pair's
own fresh share; and with its answers in a callback, for lockstep) and the lockstep
figures, and the load average beside each run. Domains: the graph runs probe for free
ones; the pair its own.
"""

import math
from types import SimpleNamespace

import pytest

from puma_fuzzy_ctc.benchmarks import loop


def test_bench_loop_reports_the_issue_figures():
    args = SimpleNamespace(duration=2.0, pair_duration=1.0, lockstep_duration=1.0, load=0,
                           priority=50)
    res = loop.run(args)
    assert set(res['ratios']['quiet']) == set(loop.RATIO_TARGETS)
    for value in res['ratios']['quiet'].values():
        assert math.isfinite(value) and value > 0
    for name in ('realtime_default', 'realtime_no_priority'):
        run = res['runs'][name]
        for key in ('stamp_gaps', 'bag_fresh_share', 'fresh_share', 'plant_steps',
                    'cpu_per_sim_s_plant', 'cpu_per_sim_s_controller', 'loadavg_1min',
                    'cpu_steal_share'):
            assert key in run, (name, key)
        assert run['plant_steps'] == 2000  # the run's duration, stepped to the end
        # the time the tick spent in the state's publish call: measured on every state
        assert 0.0 < run['plant_publish_p99'] <= run['plant_publish_max'] + 0.01
        assert 0.0 <= run['bag_fresh_share'] <= 100.0
    assert res['runs']['realtime_no_priority']['realtime'].startswith('SCHED_OTHER')
    for key in ('publisher_cpu_per_sim_s', 'echo_cpu_per_sim_s', 'rtt_p50_ms'):
        assert res['runs']['pair'][key] > 0
    # the pair's floor for the fresh share, normal and under the default run's FIFO
    assert 0.0 < res['runs']['pair']['fresh_share'] <= 100.0
    assert res['runs']['pair']['scheduling'] == 'SCHED_OTHER'
    assert res['runs']['pair_fifo']['scheduling'] == 'SCHED_FIFO 50'  # CI runs as root
    assert 0.0 < res['runs']['pair_fifo']['fresh_share'] <= 100.0
    # the lockstep ratio's pair gets its answers through a callback, the others take them
    assert res['runs']['pair_callback']['answers_by'] == 'callback'
    assert res['runs']['pair']['answers_by'] == res['runs']['pair_fifo']['answers_by'] == 'taken'
    # each ratio divides by the mean of its pair's runs before and after the graph's run
    runs = res['runs']
    callback_rtt = (runs['pair_callback']['rtt_p50_ms']
                    + runs['pair_callback_after']['rtt_p50_ms']) / 2
    assert res['ratios']['quiet']['lockstep_step_p50_over_bare_rtt_p50'] == pytest.approx(
        runs['lockstep']['lockstep_step_p50'] / callback_rtt)
    echo_cpu = (runs['pair']['echo_cpu_per_sim_s'] + runs['pair_after']['echo_cpu_per_sim_s']) / 2
    assert res['ratios']['quiet']['controller_cpu_over_bare_echo'] == pytest.approx(
        runs['realtime_no_priority']['cpu_per_sim_s_controller'] / echo_cpu)
    fifo_rtt = (runs['pair_fifo']['rtt_p50_ms'] + runs['pair_fifo_after']['rtt_p50_ms']) / 2
    assert res['ratios']['quiet_default_priority']['controller_rtt_p50_over_bare'] == (
        pytest.approx(runs['realtime_default']['rtt_controller_p50'] / fifo_rtt))
    assert res['runs']['lockstep']['lockstep_step_p50'] > 0
    for name in ('pair', 'pair_fifo', 'pair_callback', 'lockstep', 'realtime_default'):
        assert 0.0 <= res['runs'][name]['cpu_steal_share'] <= 100.0, name  # from /proc/stat
    assert set(res['targets']) == set(loop.TARGETS) | set(loop.RATIO_TARGETS)
    assert 'Machine:' in loop.markdown(res)


def test_bench_safety_measures_each_reaction_after_its_deadline_never_before():
    """``bench safety``: every cycle's reaction came, and none before its timeout."""
    from puma_fuzzy_ctc.benchmarks import safety
    res = safety.run(SimpleNamespace(repeat=1))
    fig, samples = res['figures'], res['samples_ms']
    assert fig['brake_cycles'] == res['settings']['cycles'] == 3
    # latency = the command's age at the hold, in the plant's clock, less the timeout
    assert all(math.isfinite(x) and x >= 0.0 for x in samples['brake']), samples
    assert fig['brake_latency_median_ms'] <= fig['brake_latency_max_ms']
    assert all(x >= 0.0 for x in samples['stale_hold']), samples
    assert 0.0 <= fig['cpu_steal_share'] <= 100.0
