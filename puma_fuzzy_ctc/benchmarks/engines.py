"""
Issue 21 item 5 in `bench loop --engine E`: the default run with the plant on engine E.

Targets: the plant's CPU time per simulated second at most 1.3 times the closed-form
plant's (the default run of the same `bench loop`), and at least 99.5 % of its steps
answered from the previous state (the smaller of the plant's and the bag's count).
"""

__all__ = ['engine_runs', 'engine_targets', 'CPU_RATIO_TARGET', 'FRESH_TARGET']

CPU_RATIO_TARGET = 1.3
FRESH_TARGET = 99.5


def engine_runs(args, realtime):
    """Return ``{'engine_<E>': realtime(E)}`` for ``args.engine`` E other than the default."""
    engine = getattr(args, 'engine', None) or 'closed_form'
    return {} if engine == 'closed_form' else {f'engine_{engine}': realtime(engine)}


def engine_targets(runs, target_met):
    """Return the targets of every ``engine_<name>`` run of ``runs`` against the default."""
    out = {}
    base = runs['realtime_default'].get('cpu_per_sim_s_plant', float('nan'))
    for name, rt in runs.items():
        if not name.startswith('engine_'):
            continue
        engine = name[len('engine_'):]
        ratio = rt.get('cpu_per_sim_s_plant', float('nan')) / base if base else float('nan')
        out[f'plant_cpu_ratio_{engine}'] = {
            'value': ratio, 'target': CPU_RATIO_TARGET, 'unit': 'x', 'sense': 'max',
            'met': target_met(ratio, CPU_RATIO_TARGET, 'max')}
        fresh = min(rt['fresh_share'], rt.get('bag_fresh_share', rt['fresh_share']))
        out[f'fresh_share_{engine}'] = {
            'value': fresh, 'target': FRESH_TARGET, 'unit': '%', 'sense': 'min',
            'met': target_met(fresh, FRESH_TARGET, 'min')}
    return out
