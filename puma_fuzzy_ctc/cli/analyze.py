"""
``puma-fuzzy-ctc analyze``: metrics, torques and loop timing of recorded bags.

Bags of our graph and of other setups: the states come from any JointState topic, the
reference from the bag, another trajectory topic or a scenario; without one, the figures
that need no reference (motion, torques, state period and gaps) and a line saying what would
give tracking metrics.
"""

import csv
import json
import sys
from pathlib import Path

import numpy as np

from puma_fuzzy_ctc.cli._bag_args import add_bag_options, read_bag
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.wire import PLANT_STATUS

__all__ = ['add_parser']

_TABLE = ('iae', 'itae', 'rms', 'peak', 'final', 'overshoot', 'settling_time', 'tau_peak',
          'sat_time')


def add_parser(sub):
    p = sub.add_parser(
        'analyze', help='analyse recorded runs (bags) and compare them side by side',
        description='Per-joint tracking metrics, torque figures and loop timing of rosbag2 '
                    'bags (MCAP or sqlite3 directories, or bare .mcap files), written by '
                    'this package or by standard tools.')
    p.add_argument('bags', nargs='+', metavar='BAG', help='bag directories or .mcap files')
    add_bag_options(p)
    p.add_argument('--resimulate', default='', metavar='MODE',
                   help='also run each recorded scenario offline with this controller '
                        '(pd, flc, lyapunov) and show it beside the recording')
    p.add_argument('--gains', default='', metavar='YAML',
                   help='gains file for --resimulate (default: the mode\'s defaults)')
    p.add_argument('--json', default='', metavar='PATH', help='write all figures as JSON')
    p.add_argument('--csv', default='', metavar='PATH',
                   help='write the per-joint metrics as CSV (one row per run and joint)')
    p.add_argument('--out', default='', metavar='DIR',
                   help='directory for the PNG plots (default: next to the first bag)')
    p.add_argument('--no-plots', action='store_true', help='skip the PNG plots')
    p.set_defaults(func=_run)


def _metrics_table(analyses):
    from puma_fuzzy_ctc.evaluation.tables import metric_table
    return metric_table([((a.label,), a.metrics) for a in analyses], ('run',), _TABLE,
                        link='joint')


def _motion_table(analyses):
    from puma_fuzzy_ctc.evaluation.tables import format_value, markdown_table

    def cell(values, j):
        return format_value(values[j]) if values else '-'
    header = ('run', 'joint', 'q min', 'q max', 'range [rad]', 'peak qd [rad/s]',
              'peak tau [N m]', 'rms tau [N m]', 'state period p50/p99/max [ms]',
              'gaps (missing)')
    rows = []
    for a in analyses:
        m = a.motion
        if not m:
            continue
        pp = m['period_ms']
        period = '-' if pp is None else f'{pp["p50"]:.3f} / {pp["p99"]:.3f} / {pp["max"]:.3f}'
        for j, name in enumerate(m['joints']):
            rows.append((a.label, name, cell(m['q_min'], j), cell(m['q_max'], j),
                         cell(m['range'], j), cell(m['qd_peak'], j), cell(m['tau_peak'], j),
                         cell(m['tau_rms'], j), period,
                         f'{m["gaps"]} ({m["missing_states"]})'))
    return markdown_table(header, rows)


def _timing_table(analyses):
    from puma_fuzzy_ctc.evaluation.tables import markdown_table
    header = ('run', 'plant period p50/p99/max [ms]', 'round trip p50/p99 [ms]',
              'states with a command', 'command age p50/p99 [ms]', 'overruns',
              'fresh commands')
    rows = []
    for a in analyses:
        if not a.timing:
            continue
        pp, rt = a.timing.get('plant_period'), a.timing.get('round_trip')
        period = '-' if pp is None else f'{pp["p50"]:.3f} / {pp["p99"]:.3f} / {pp["max"]:.3f}'
        trip = '-' if rt is None else f'{rt["p50"]:.3f} / {rt["p99"]:.3f}'
        share = a.timing.get('commands_matched')
        diag = a.timing.get('diagnostics', {}).get(PLANT_STATUS, {})
        age = (f'{diag["command_age_p50_ms"]} / {diag["command_age_p99_ms"]}'
               if 'command_age_p50_ms' in diag else '-')
        rows.append((a.label, period, trip, '-' if share is None else f'{100 * share:.2f} %',
                     age, diag.get('overruns', '-'), diag.get('fresh_share', '-')))
    return markdown_table(header, rows)


def _to_json(a):
    def clean(v):
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items() if not str(k).startswith('_')}
        if isinstance(v, (np.ndarray, list, tuple)):
            return [clean(x) for x in v]
        if isinstance(v, (float, np.floating)):
            return float(v) if np.isfinite(v) else None
        if isinstance(v, np.integer):
            return int(v)
        return v
    return {'label': a.label, 'kind': a.kind, 'samples': int(a.t.size),
            'duration': float(a.t[-1] - a.t[0]), 'metrics': clean(a.metrics),
            'timing': clean(a.timing), 'motion': clean(a.motion), 'warnings': a.warnings,
            'settings': clean(a.settings)}


def _labels(paths):
    names = [Path(p).name or str(p) for p in paths]
    if len(set(names)) == len(names):
        return names
    return [str(p) for p in paths]


def _run(args):
    from puma_fuzzy_ctc.control.laws import load_gains
    from puma_fuzzy_ctc.evaluation.analysis import NO_REFERENCE_HINT, analyze_run, resimulate

    if args.resimulate:
        from puma_fuzzy_ctc.control.laws import mode_code
        mode_code(args.resimulate)
    if args.gains and not args.resimulate:
        raise UserError('--gains goes with --resimulate MODE')
    for flag, target in (('--json', args.json), ('--csv', args.csv)):
        parent = Path(target).parent if target else None
        if parent is not None and not parent.is_dir():
            raise UserError(f'{flag} {target}: directory {str(parent)!r} does not exist; '
                            f'create it or choose another path')
    gains = load_gains(args.gains, args.resimulate) if args.gains else None
    analyses, pairs = [], []
    for path, label in zip(args.bags, _labels(args.bags)):
        run = read_bag(path, args)
        a = analyze_run(run, label=label)
        print(f'{label}: states from {run.topics["state"]}, joints {list(run.joints)}'
              + ('' if run.joint_map.is_identity else f', joint map {run.joint_map.as_dict()}'),
              file=sys.stderr)
        for w in a.warnings:
            print(f'warning: {label}: {w}', file=sys.stderr)
        analyses.append(a)
        sim = None
        if args.resimulate:
            sim = resimulate(run, args.resimulate, gains=gains)
            sim.label = f'{label} ({sim.label})'
            analyses.append(sim)
        pairs.append((a, sim))
    tracked = [a for a in analyses if a.metrics]
    if tracked:
        print(_metrics_table(tracked))
        print()
    print(_motion_table(analyses))
    print()
    print(_timing_table(analyses))
    if len(tracked) < len(analyses):
        print(f'\n{NO_REFERENCE_HINT}')
    if args.json:
        Path(args.json).write_text(json.dumps([_to_json(a) for a in analyses], indent=1))
    if args.csv:
        with open(args.csv, 'w', newline='') as fh:
            writer = csv.writer(fh)
            names = sorted({m for a in analyses for m in a.metrics})
            writer.writerow(['run', 'joint'] + names)
            for a in analyses:
                for j in range(3):
                    writer.writerow([a.label, j + 1] + [
                        float(a.metrics[m][j]) if m in a.metrics else '' for m in names])
    if not args.no_plots:
        _plots(args, analyses, pairs)
    return 0


def _plots(args, analyses, pairs):
    from puma_fuzzy_ctc.evaluation.analysis import as_plot_run
    from puma_fuzzy_ctc.evaluation.plots import (plot_errors, plot_run, plot_timing_histogram,
                                                 plot_torques, plot_tracking)
    first = Path(args.bags[0])
    out = Path(args.out) if args.out else (first if first.is_dir() else first.parent)
    out.mkdir(parents=True, exist_ok=True)
    runs = {a.label: as_plot_run(a) for a in analyses}
    stem = 'analysis' if len(args.bags) > 1 else 'analysis_' + Path(first).stem
    limits = analyses[0].settings.get('torque_limits')
    written = [plot_run(out / f'{stem}_run.png', runs, 'position vs reference, error, torque',
                        limits)]
    if any(a.metrics for a in analyses):
        written += [plot_tracking(out / f'{stem}_tracking.png', runs, 'tracking'),
                    plot_errors(out / f'{stem}_errors.png', runs, 'error per link')]
    written.append(plot_torques(out / f'{stem}_torques.png', runs, 'applied torque',
                                analyses[0].settings.get('torque_limits')))
    series = {}
    for a, _ in pairs:
        series[f'{a.label} plant period'] = a.timing.get('_period_samples')
        series[f'{a.label} round trip'] = a.timing.get('_round_trip_samples')
    written.append(plot_timing_histogram(out / f'{stem}_timing.png', series, 'loop timing'))
    print(f'\nwrote {len(written)} plots to {out}', file=sys.stderr)
