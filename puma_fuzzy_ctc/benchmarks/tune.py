"""
Benchmark of the prisoner's-dilemma tuner: population 64, 30 generations, 4 s runs.

Target: at most 60 s wall-clock for the whole tuning (issue 4). The compile of the
simulation kernel (numba, cached on disk after the first run) is done before the clock
starts. ``python -m puma_fuzzy_ctc.benchmarks.tune [--repeat N]`` prints the result as JSON.
"""

import argparse
import json
import statistics
import sys
import time

__all__ = ['run', 'TARGET_S', 'DEFAULTS', 'MAX_REPEAT']

TARGET_S = 60.0
MAX_REPEAT = 3
DEFAULTS = {'mode': 'lyapunov', 'method': 'pd-game', 'update': 'fuzzy', 'population': 64,
            'generations': 30, 'duration': 4.0, 'repeat': 1, 'seed': 0}


def _options(args):
    opts = dict(DEFAULTS)
    if args is None:
        return opts
    source = args if isinstance(args, dict) else vars(args)
    for key in DEFAULTS:
        value = source.get(key)
        if value is not None:
            opts[key] = type(DEFAULTS[key])(value)
    return opts


def run(args=None):
    """
    Time the tuner.

    Parameters
    ----------
    args : argparse.Namespace, dict or None
        Optional overrides of `DEFAULTS` (``mode``, ``method``, ``update``,
        ``population``, ``generations``, ``duration``, ``repeat``, ``seed``); ``None``
        values keep the defaults. ``repeat`` is capped at `MAX_REPEAT` rounds.

    Returns
    -------
    dict
        ``settings``, ``figures`` (median wall time over the rounds, budget, rates),
        ``targets`` (the 60 s target, met or not) and ``machine``, the layout
        ``puma-fuzzy-ctc bench`` prints.

    """
    from puma_fuzzy_ctc import tuning
    from puma_fuzzy_ctc.machine import load_average, machine_details
    opts = _options(args)
    # one round is about a minute: `bench`'s default of 7 rounds would take a quarter hour
    opts['repeat'] = min(max(1, opts['repeat']), MAX_REPEAT)
    # compile (or load the cached) kernel outside the timed region
    warm = tuning.TuningCost(opts['mode'], duration=0.01)
    tuning.tune(opts['mode'], population=9, generations=1, cost=warm)
    times, result = [], None
    load_before = load_average()
    for _ in range(max(1, opts['repeat'])):
        cost = tuning.TuningCost(opts['mode'], duration=opts['duration'])
        t0 = time.perf_counter()
        result = tuning.tune(opts['mode'], population=opts['population'],
                             generations=opts['generations'], seed=opts['seed'],
                             method=opts['method'], update=opts['update'], cost=cost)
        times.append(time.perf_counter() - t0)
    wall = statistics.median(times)
    ticks = result.n_runs * (round(opts['duration'] / 1e-3) + 1)
    info = machine_details()
    info['load_average_before'] = load_before
    figures = {
        'wall_s (median)': round(wall, 3), 'wall_s (all rounds)': [round(t, 3) for t in times],
        'simulations': result.n_simulations, 'closed-loop runs': result.n_runs,
        'batched simulate calls': result.n_calls,
        'runs per s': round(result.n_runs / wall, 1),
        'control ticks per s': round(ticks / wall), 'best cost': result.cost,
    }
    targets = {'tune wall-clock': {'value': round(wall, 3), 'target': TARGET_S, 'unit': 's',
                                   'sense': 'max', 'met': wall <= TARGET_S}}
    return {'name': 'tune', 'settings': opts, 'figures': figures, 'targets': targets,
            'machine': info}


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m puma_fuzzy_ctc.benchmarks.tune',
                                description=__doc__.splitlines()[0])
    for key, value in DEFAULTS.items():
        p.add_argument('--' + key, type=type(value), default=value)
    print(json.dumps(run(p.parse_args(argv)), indent=2))
    return 0


if __name__ == '__main__':
    sys.exit(main())
