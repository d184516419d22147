"""
``bench loop --burst-load S [S ...]``: the loop and the bare pair under the same burst load.

For each share ``S`` (percent of every CPU, `puma_fuzzy_ctc.benchmarks.load.BurstLoad`: a
SCHED_FIFO 90 spinner per CPU, above every thread of ours) the FIFO pair runs, then the
default-settings realtime graph with its recorder, then the FIFO pair again, all under one
load. Issue 25 item 4 asks that the loop degrade no worse than rclpy itself:

    missed share of the run <= 1.5 x missed share of the pair (mean of its two runs) + 0.2

where the run's missed share is the share of plant steps that did not apply the command
computed from the previous state (100 - the fresh share; the bag's count where lower) and
the pair's is its publisher's 1 ms deadlines without a tick on time carrying the answer to
the state before it (a deadline its timer skipped counts, as a plant step does); and no
state is missing from the bag (``stamp_gaps`` 0, every state the plant published there).
"""

__all__ = ['DEGRADATION_FACTOR', 'DEGRADATION_SLACK', 'burst_runs', 'degradation']

#: Issue 25 item 4: the run's missed share may be this times the pair's ...
DEGRADATION_FACTOR = 1.5
#: ... plus this many points.
DEGRADATION_SLACK = 0.2


def _tag(share):
    return f'burst{share:g}'


def burst_runs(shares, pair, realtime, seed=0):
    """
    Run the pair, the graph and the pair again under each burst share; return the runs.

    Parameters
    ----------
    shares : sequence of float
        Percent of every CPU the load takes (each 0..95; 0 is a run without a load).
    pair : callable
        ``pair()`` -> the FIFO pair's figures (``fresh_share`` among them).
    realtime : callable
        ``realtime(tag)`` -> the default run's figures (``fresh_share``,
        ``bag_fresh_share``, ``stamp_gaps``, ``bag_states``, ``plant_steps``).
    seed : int
        Seed of the load's bursts.

    Returns
    -------
    dict
        ``{'pair_fifo_<tag>', 'realtime_default_<tag>', 'pair_fifo_<tag>_after'}`` for each
        share, each with the load's report under ``burst_load``.

    """
    from puma_fuzzy_ctc.benchmarks.load import BurstLoad
    runs = {}
    for share in shares:
        tag = _tag(share)
        with BurstLoad(share, seed=seed) as bl:
            before = pair()
            graph = realtime(f'default_{tag}')
            after = pair()
        for name, fig in ((f'pair_fifo_{tag}', before), (f'realtime_default_{tag}', graph),
                          (f'pair_fifo_{tag}_after', after)):
            runs[name] = {**fig, 'burst_load': bl.report}
    return runs


def degradation(runs, shares):
    """
    Return issue 25 item 4's figures and whether each holds, per share.

    ``{tag: {'missed_run', 'missed_pair', 'bound', 'met', 'stamp_gaps', 'complete_bag'}}``;
    a figure that is not a number never meets its bound.
    """
    out = {}
    for share in shares:
        tag = _tag(share)
        graph = runs[f'realtime_default_{tag}']
        fresh = min(graph['fresh_share'], graph.get('bag_fresh_share', graph['fresh_share']))
        pair_fresh = (runs[f'pair_fifo_{tag}']['fresh_share']
                      + runs[f'pair_fifo_{tag}_after']['fresh_share']) / 2
        missed_run, missed_pair = 100.0 - fresh, 100.0 - pair_fresh
        bound = DEGRADATION_FACTOR * missed_pair + DEGRADATION_SLACK
        gaps = graph.get('stamp_gaps', float('nan'))
        # the initial state and one per step, every one of them in the bag
        complete = gaps == 0 and graph.get('bag_states', 0) >= graph.get('plant_steps', 0) + 1
        out[tag] = {'share': share, 'missed_run': round(missed_run, 3),
                    'missed_pair': round(missed_pair, 3), 'bound': round(bound, 3),
                    'met': bool(missed_run <= bound) and complete,
                    'stamp_gaps': gaps, 'complete_bag': bool(complete),
                    'steal_share': graph['burst_load'].get('cpu_steal_share')}
    return out
