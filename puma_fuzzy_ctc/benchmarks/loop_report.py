"""
The loop benchmark's report and command line.

`markdown` renders its figures as tables (for docs/benchmarks.md); `main` is
``python -m puma_fuzzy_ctc.benchmarks.loop``.
"""

import argparse
from pathlib import Path

__all__ = ['markdown', 'main']


def _cell(value):
    return f'{value:.4g}' if isinstance(value, float) else str(value)


def markdown(res):
    """Return the benchmark's figures as Markdown (for docs/benchmarks.md)."""
    from puma_fuzzy_ctc.benchmarks.loop import RATIO_TARGETS
    m = res['machine']
    lines = [f"Machine: {m['nproc']} CPUs, {m['cpu']}, Python {m['python']}, load average "
             f"{m['load_average'][0]} at start, "
             f"{res['settings']['loadavg_1min_at_end']} at end.", '']
    # the gated run first; an engine run (`bench loop --engine`) beside it, with its steal
    graph = sorted((k for k in res['runs'] if k.startswith(('realtime', 'engine_'))),
                   key=lambda k: k != 'realtime_default')
    lines += ['| figure | ' + ' | '.join(graph) + ' | unit |',
              '|---' * (len(graph) + 2) + '|']
    keys = list(res['runs']['realtime_default'])
    for key in keys:
        cells = ' | '.join(_cell(res['runs'][g].get(key, '')) for g in graph)
        lines.append(f'| {key} | {cells} | {_unit(key)} |')
    pairs = [k for k in res['runs'] if k.startswith('pair_fifo_burst')]
    for name in ('pair', 'pair_after', 'pair_fifo', 'pair_fifo_after', 'pair_callback',
                 'pair_callback_after', 'pair_loaded', 'pair_fifo_idle_spin', 'lockstep',
                 *pairs):
        if name in res['runs']:
            items = res['runs'][name].items()
            lines += ['', f'{name}: ' + ', '.join(f'{k} {_cell(v)}' for k, v in items)]
    lines += ['', '| ratio | ' + ' | '.join(res['ratios']) + ' | target |',
              '|---' * (len(res['ratios']) + 2) + '|']
    for key, target in RATIO_TARGETS.items():
        cells = ' | '.join(_cell(r[key]) for r in res['ratios'].values())
        lines.append(f'| {key} | {cells} | <= {target} |')
    if res.get('degradation'):
        lines += ['', '| burst load | steal | missed, run | missed, pair | bound | '
                  'complete bag | met |', '|---|---|---|---|---|---|---|']
        for d in res['degradation'].values():
            lines.append(f"| {d['share']:g} % | {_cell(d['steal_share'])} % | "
                         f"{d['missed_run']} | {d['missed_pair']} | {d['bound']} | "
                         f"{'yes' if d['complete_bag'] else 'no'} | "
                         f"{'yes' if d['met'] else 'no'} |")
    if res.get('viewer'):
        lines += ['', 'Live view (the default run again with a viewer connected): '
                  + ', '.join(f'{k} {_cell(v)}' for k, v in res['viewer'].items())]
    lines += ['', '| target | value | bound | met |', '|---|---|---|---|']
    for key, t in res['targets'].items():
        rel = '>=' if t['sense'] == 'min' else '<='
        lines.append(f"| {key} | {_cell(t['value'])} {t['unit']} | {rel} {t['target']} | "
                     f"{'yes' if t['met'] else 'no'} |")
    lines += ['', f"Settings: {res['settings']}"]
    return '\n'.join(lines) + '\n'


_UNITS = {'fresh_share': '%', 'fresh_by_deadline_share': '%', 'bag_fresh_share': '%',
          'bag_fresh_share_strict': '%',
          'wall_s': 's', 'sim_s': 's', 'loadavg_1min': '',
          'cpu_steal_share': '% of CPU time'}


def _unit(key):
    if key in _UNITS:
        return _UNITS[key]
    if key.startswith('cpu_per_sim_s'):
        return 'CPU s / sim s'
    if key.startswith('cpu_'):
        return '% of one core'
    if key.startswith('controller_compute'):
        return 'us'
    if key.endswith(('_p50', '_p99', '_max')):
        return 'ms'
    return ''


def main(argv=None):
    """``python -m puma_fuzzy_ctc.benchmarks.loop``: print (and optionally write) figures."""
    from puma_fuzzy_ctc.benchmarks import loop
    parser = argparse.ArgumentParser(description=loop.__doc__.strip().split('\n')[0])
    parser.add_argument('--duration', type=float, default=30.0,
                        help='each realtime run, simulated s (default 30)')
    parser.add_argument('--pair-duration', type=float, default=10.0,
                        help='the bare pair, s (default 10)')
    parser.add_argument('--lockstep-duration', type=float, default=5.0,
                        help='the lockstep run, simulated s (default 5)')
    parser.add_argument('--load', type=int, default=0,
                        help='also run with this many busy-looping processes (default 0)')
    parser.add_argument('--idle-spin', type=int, default=0,
                        help='also run the default run and the FIFO pair with this many '
                             'SCHED_IDLE busy loops (default 0)')
    parser.add_argument('--engine', default='closed_form', choices=('closed_form', 'mujoco'),
                        help='also the default run on this plant engine (engines.py)')
    parser.add_argument('--burst-load', type=float, nargs='*', default=[], metavar='SHARE',
                        help='also run the FIFO pair and the default run under a burst load '
                             'taking SHARE %% of every CPU (puma-fuzzy-ctc load), each share '
                             'given')
    parser.add_argument('--priority', type=int, default=50,
                        help="thread_priority of the default run (default 50, the nodes')")
    parser.add_argument('--echo', action='store_true',
                        help='run the echo node beside the controller (the plant then has a '
                             'reader and a subscription more)')
    parser.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None,
                        metavar='PORT',
                        help='every realtime run with the live view (foxglove_view) on PORT '
                             '(default 8765) and a viewer subscribed to all its channels')
    parser.add_argument('--out', default='', help='write the Markdown tables here')
    parser.add_argument('--json', default='', help='write every figure as JSON here')
    args = parser.parse_args(argv)
    for flag, value in (('--load', args.load), ('--idle-spin', args.idle_spin)):
        if not 0 <= value <= 64:
            parser.error(f'{flag} must be within 0..64 processes; got {value}')
    for share in args.burst_load:
        if not 0 <= share <= 95:
            parser.error(f'--burst-load must be within 0..95 %; got {share:g}')
    if not 0 <= args.priority <= 99:
        parser.error(f'--priority must be within 0..99 (SCHED_FIFO); got {args.priority}')
    from puma_fuzzy_ctc.errors import UserError
    from puma_fuzzy_ctc.graph.processes import check_output_file
    for flag, path in (('--out', args.out), ('--json', args.json)):
        if path:
            try:  # before the runs, not after them
                check_output_file(path, flag)
            except UserError as exc:
                parser.error(str(exc))
    from puma_fuzzy_ctc.benchmarks.loop import run
    res = run(args)
    text = markdown(res)
    print(text)
    if args.out:
        Path(args.out).write_text(text)
    if args.json:
        import json
        Path(args.json).write_text(json.dumps(res, indent=1, default=str))
    return 0
