"""The loop benchmark's report: its figures as Markdown tables (for docs/benchmarks.md)."""

__all__ = ['markdown']


def _cell(value):
    return f'{value:.4g}' if isinstance(value, float) else str(value)


def markdown(res):
    """Return the benchmark's figures as Markdown (for docs/benchmarks.md)."""
    from puma_fuzzy_ctc.benchmarks.loop import RATIO_TARGETS
    m = res['machine']
    lines = [f"Machine: {m['nproc']} CPUs, {m['cpu']}, Python {m['python']}, load average "
             f"{m['load_average'][0]} at start, "
             f"{res['settings']['loadavg_1min_at_end']} at end.", '']
    graph = sorted((k for k in res['runs'] if k.startswith('realtime')),
                   key=lambda k: k != 'realtime_default')   # the gated run first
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
