"""Issue 25 item 4's bound: the loop under a burst load against the bare pair under it."""

import pytest

from puma_fuzzy_ctc.benchmarks import burst


def _runs(tag, fresh, bag_fresh, pair_before, pair_after, gaps=0, states=1001, steps=1000):
    load = {'cpu_steal_share': 0.5}
    return {f'pair_fifo_{tag}': {'fresh_share': pair_before, 'burst_load': load},
            f'pair_fifo_{tag}_after': {'fresh_share': pair_after, 'burst_load': load},
            f'realtime_default_{tag}': {'fresh_share': fresh, 'bag_fresh_share': bag_fresh,
                                        'stamp_gaps': gaps, 'bag_states': states,
                                        'plant_steps': steps, 'burst_load': load}}


def test_bound_is_one_and_a_half_times_the_pairs_missed_share_plus_a_fifth_point():
    # pair misses 2 and 4 % (mean 3): bound 1.5 * 3 + 0.2 = 4.7 points
    d = burst.degradation(_runs('burst20', 95.4, 99.0, 98.0, 96.0), [20])['burst20']
    assert d['missed_pair'] == pytest.approx(3.0)
    assert d['bound'] == pytest.approx(4.7)
    assert d['missed_run'] == pytest.approx(4.6) and d['met']
    d = burst.degradation(_runs('burst20', 95.2, 99.0, 98.0, 96.0), [20])['burst20']
    assert d['missed_run'] == pytest.approx(4.8) and not d['met']


def test_the_bags_count_is_used_where_it_is_lower():
    d = burst.degradation(_runs('burst10', 99.0, 90.0, 99.0, 99.0), [10])['burst10']
    assert d['missed_run'] == pytest.approx(10.0) and not d['met']


@pytest.mark.parametrize('gaps, states', [(1, 1001), (0, 1000), (float('nan'), 1001)])
def test_a_state_missing_from_the_bag_fails_the_bound_whatever_the_shares(gaps, states):
    d = burst.degradation(_runs('burst20', 100.0, 100.0, 90.0, 90.0, gaps, states),
                          [20])['burst20']
    assert not d['complete_bag'] and not d['met']


def test_runs_are_pair_graph_pair_under_one_load_per_share():
    calls = []

    def pair():
        calls.append('pair')
        return {'fresh_share': 99.0}

    def realtime(tag):
        calls.append(tag)
        return {'fresh_share': 99.0}
    runs = burst.burst_runs([0, 0.0], pair, realtime, seed=4)
    assert calls == ['pair', 'default_burst0', 'pair'] * 2
    assert set(runs) == {'pair_fifo_burst0', 'realtime_default_burst0',
                         'pair_fifo_burst0_after'}
    assert runs['realtime_default_burst0']['burst_load']['seed'] == 4
