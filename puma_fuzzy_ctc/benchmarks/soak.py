"""
``puma-fuzzy-ctc bench soak``: a long realtime run; memory growth and deadline misses.

One realtime run of the whole graph (plant, controller, reference, recorder) on the ramp
scenario, 600 s by default (``--duration``). Every ``interval`` seconds (60 s, or a tenth of
the run when shorter) it samples each process's resident memory (``/proc/<pid>/status``
VmRSS) and the plant's and controller's diagnostics, and reports per interval:

* plant overruns (ticks later than 1.5 periods), late steps (steps integrated without a
  tick of their own), hold ticks (no fresh command within ``command_timeout``), and the
  share of cycles that applied the answer to the previous state;
* resident memory of every process, and its growth from the first sample (taken after
  one interval, once the kernels are loaded and the queues are full) to the last.

Not run in CI (10 minutes of two busy cores). ``python -m puma_fuzzy_ctc.benchmarks.soak
--duration 600 [--json PATH]`` runs it outside the bench command too.
"""

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, PLANT_STATUS

__all__ = ['run', 'main']

_PLANT_KEYS = ('cycles', 'overruns', 'late_steps', 'holds', 'fresh', 'stale_cycles')


def _rss_mb(pid):
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float('nan')


class _Sampler:
    def __init__(self):
        self.t0 = time.monotonic()
        self.rows = []

    def __call__(self, graph):
        plant = graph.plant_figures()
        ctrl = graph.diagnostics.get(CONTROLLER_STATUS, {})
        row = {'t_s': round(time.monotonic() - self.t0, 1),
               'rss_mb': {n: round(_rss_mb(p.pid), 2) for n, p in graph.procs.items()}}
        for k in _PLANT_KEYS:
            try:
                row[k] = int(float(plant.get(k, 'nan')))
            except ValueError:
                row[k] = None
        row['controller_cycles'] = ctrl.get('cycles')
        row['controller_rejected'] = ctrl.get('rejected_states')
        row['period_max_ms'] = plant.get('period_max_ms')
        self.rows.append(row)
        print(f"soak t={row['t_s']:.0f}s cycles={row['cycles']} overruns={row['overruns']} "
              f"holds={row['holds']} rss={row['rss_mb']}", file=sys.stderr, flush=True)


def _intervals(rows):
    out = []
    prev = {k: 0 for k in _PLANT_KEYS}
    prev_t = 0.0
    for r in rows:
        if any(r[k] is None for k in _PLANT_KEYS):
            continue
        d = {k: r[k] - prev[k] for k in _PLANT_KEYS}
        out.append({'from_s': prev_t, 'to_s': r['t_s'], **d,
                    'fresh_share_pct': round(100.0 * d['fresh'] / d['cycles'], 3)
                    if d['cycles'] else None})
        prev, prev_t = {k: r[k] for k in _PLANT_KEYS}, r['t_s']
    return out


def run(args):
    """Run the soak; return ``{'machine', 'figures', 'intervals', 'samples', 'settings'}``."""
    from puma_fuzzy_ctc.graph.launcher import free_domain_id, run_graph
    from puma_fuzzy_ctc.control.reference import load_scenario
    from puma_fuzzy_ctc.machine import machine_details
    duration = float(getattr(args, 'duration', None) or 600.0)
    interval = float(getattr(args, 'interval', None) or min(60.0, duration / 10.0))
    info = machine_details()
    sampler = _Sampler()
    scenario = load_scenario('ramp', duration=duration)
    with tempfile.TemporaryDirectory(prefix='bench_soak_') as tmp:
        out = run_graph(Path(tmp) / 'soak', 'lyapunov', scenario, duration, 'realtime',
                        domain_id=free_domain_id(), monitor=sampler, monitor_period=interval)
        bag_mb = sum(f.stat().st_size for f in (Path(tmp) / 'soak').glob('*')) / 2**20
    rows = sampler.rows
    plant = out.diagnostics.get(PLANT_STATUS, {})
    figures = {'duration_s': duration, 'wall_time_s': round(out.wall_time, 2),
               'bag_mb': round(bag_mb, 1)}
    for k in _PLANT_KEYS + ('period_p99_ms', 'period_max_ms', 'fresh_share'):
        figures[f'plant_{k}'] = plant.get(k)
    if len(rows) >= 2:
        first, last = rows[0], rows[-1]
        minutes = (last['t_s'] - first['t_s']) / 60.0
        for name in last['rss_mb']:
            a, b = first['rss_mb'].get(name), last['rss_mb'][name]
            if a is None:
                continue
            figures[f'{name}_rss_mb'] = b
            figures[f'{name}_rss_growth_mb'] = round(b - a, 2)
            if minutes > 0:
                figures[f'{name}_rss_growth_mb_per_min'] = round((b - a) / minutes, 3)
    return {'machine': info, 'figures': figures, 'intervals': _intervals(rows),
            'samples': rows, 'settings': {'mode': 'lyapunov', 'scenario': 'ramp',
                                          'clock': 'realtime', 'recorder': True,
                                          'sample_interval_s': interval}}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=600.0)
    parser.add_argument('--interval', type=float, default=None)
    parser.add_argument('--json', default='')
    args = parser.parse_args(argv)
    res = run(args)
    text = json.dumps(res, indent=1, default=str)
    if args.json:
        Path(args.json).write_text(text)
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
