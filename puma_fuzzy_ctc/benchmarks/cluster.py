"""
Benchmark of the Dask cluster option: 2 local workers against in process, same machine.

A Monte Carlo of the comparison (``compare --monte-carlo``'s work: one mode, one scenario,
``draws`` uncertain plants) is run in process and on a `distributed.LocalCluster` of 2
worker processes (127.0.0.1), alternately, ``repeat`` times each; the figures are the medians
and their same-run ratio. The cluster's start-up (a few seconds) is outside the timed region,
and one untimed round on each warms the numba kernels of every process. The two results are
checked bit-identical. On a machine shared with other work the ratio says little; the
machine's load average is in the output for that reason.
"""

import statistics
import time

__all__ = ['run', 'DEFAULTS']

DEFAULTS = {'mode': 'flc', 'scenario': 'step', 'draws': 64, 'duration': 5.0, 'repeat': 3,
            'workers': 2}


def _options(args):
    opts = dict(DEFAULTS)
    source = {} if args is None else (args if isinstance(args, dict) else vars(args))
    for key in DEFAULTS:
        if source.get(key) is not None:
            opts[key] = type(DEFAULTS[key])(source[key])
    return opts


def _timed(cfg, cluster):
    from puma_fuzzy_ctc.evaluation.comparison import run_comparison
    t0 = time.perf_counter()
    res = run_comparison(cfg, cluster=cluster)
    return time.perf_counter() - t0, res.monte_carlo


def run(args=None):
    """
    Time a Monte Carlo in process and on 2 local Dask workers.

    Returns
    -------
    dict
        ``settings``, ``figures`` (median wall times, the speed-up in process / cluster, the
        bit-identity check), ``targets`` (none) and ``machine``.

    """
    import numpy as np
    from puma_fuzzy_ctc.evaluation.cluster import Cluster
    from puma_fuzzy_ctc.evaluation.comparison import ComparisonConfig
    from puma_fuzzy_ctc.tuning.study import machine
    opts = _options(args)
    cfg = ComparisonConfig(modes=(opts['mode'],), scenarios=(opts['scenario'],),
                           duration=opts['duration'], monte_carlo=opts['draws'])
    local, dask = [], []
    with Cluster() as inproc, Cluster(workers=opts['workers']) as workers:
        _timed(cfg, inproc), _timed(cfg, workers)   # warm every process's kernels
        for _ in range(min(max(1, opts['repeat']), 5)):   # bench's default 7 is long here
            t, a = _timed(cfg, inproc)
            local.append(t)
            t, b = _timed(cfg, workers)
            dask.append(t)
    same = all(np.array_equal(a[k][m][s], b[k][m][s], equal_nan=True)
               for k in a for m in a[k] if m != 'diverged' for s in ('mean', 'p95'))
    med_local, med_dask = statistics.median(local), statistics.median(dask)
    return {'settings': opts,
            'figures': {'in_process_median_s': med_local,
                        f'{opts["workers"]}_workers_median_s': med_dask,
                        'speed_up': med_local / med_dask, 'bit_identical': same,
                        'rounds': len(local)},
            'targets': {}, 'machine': machine()}
