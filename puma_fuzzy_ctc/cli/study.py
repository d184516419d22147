"""``puma-fuzzy-ctc study``: seeded studies of tuned controllers (tuning/studies.py)."""

import json
import sys
from pathlib import Path

from puma_fuzzy_ctc.cli.main import output_directory
from puma_fuzzy_ctc.control.modes import MODES
from puma_fuzzy_ctc.errors import UserError

__all__ = ['add_parser', 'tables_markdown', 'table2_markdown', 'robustness_markdown',
           'effort_markdown']

STUDIES = ('lyapunov-tables', 'table2', 'robustness', 'effort', 'mismatch')


def add_parser(sub):
    p = sub.add_parser(
        'study', help='seeded studies: the admissible Lyapunov tables, the paper\'s Table 2',
        description='lyapunov-tables: the four rule tables that meet the Lyapunov condition '
                    '(config/rules/), lyapunov mode, default gains and gains tuned per '
                    'table. table2: the three modes with their tuned gains, error per link '
                    'on step and ramp, nominal and uncertain, with the per-link ranking. '
                    'Both tune with the prisoner\'s-dilemma game (fuzzy update) once per '
                    'seed and report the mean and the spread over the seeds; table2 also '
                    'writes table2_gains.yaml (each mode\'s lowest-cost seed). robustness: '
                    'the gains of --gains under joint friction, sensor noise and delay. '
                    'effort: the modes scaled to the same RMS torque. mismatch: each mode, '
                    'default and tuned (--gains, default docs/tuned_gains.yaml) gains, '
                    'against the MuJoCo plant with friction, a payload, links off by 30 %.')
    p.add_argument('study', choices=STUDIES, help='which study')
    p.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2],
                   help='tuner seeds (default: 0 1 2)')
    p.add_argument('--population', type=int, default=36, help='lattice sites (default 36)')
    p.add_argument('--generations', type=int, default=20, help='generations (default 20)')
    p.add_argument('--b', type=float, default=1.9, help='temptation b (default 1.9)')
    p.add_argument('--modes', nargs='+', default=list(MODES), choices=MODES, metavar='MODE',
                   help=f'table2: modes to tune, of {", ".join(MODES)} (default: all)')
    p.add_argument('--pd-box', choices=('default', 'matched'), default='default',
                   help="table2: pd's search box; matched widens it to the linearised gains "
                        "the fuzzy modes' box reaches")
    p.add_argument('--draws', type=int, default=20,
                   help='uncertain plant draws per evaluation (default 20)')
    p.add_argument('--draw-seed', type=int, default=2, help='seed of the draws (default 2)')
    p.add_argument('--gains', default='', metavar='YAML',
                   help='robustness, effort: gains file (tuner format, e.g. '
                        'table2_gains.yaml); modes it lacks use the defaults')
    p.add_argument('--noise-seeds', type=int, nargs='+', default=[0, 1, 2],
                   help='robustness: seeds of the sensor noise (default: 0 1 2)')
    p.add_argument('--out', default='results/study', metavar='DIR',
                   help='directory for <study>.json and <study>.md (default results/study)')
    p.set_defaults(func=_run)


def _cell(stats, j):
    return f'{stats["mean"][j]:.4g} ± {stats["std"][j]:.2g}'


def tables_markdown(result):
    """Render the Lyapunov-tables study per link: default IAE, tuned mean ± spread."""
    from puma_fuzzy_ctc.evaluation.tables import markdown_table
    head = ['scenario', 'plant', 'table'] + [f'default IAE link {j + 1}' for j in range(3)] \
        + [f'tuned IAE link {j + 1} (mean ± sd)' for j in range(3)]
    rows = []
    scenarios = result['settings']['scenarios']
    for name in scenarios:
        for case in ('nominal', 'uncertain'):
            for table, entry in result['tables'].items():
                d = entry['default'][name][case]
                t = entry['tuned']['summary'][name][case]
                rows.append([name, case, table] + [f'{d[j]:.4g}' for j in range(3)]
                            + [_cell(t, j) for j in range(3)])
    return markdown_table(head, rows)


def table2_markdown(result):
    """Render the paper's Table 2 shape: IAE per link, mean ± spread, and the ranking."""
    from puma_fuzzy_ctc.evaluation.tables import markdown_table
    head = ['scenario', 'plant', 'mode'] + [f'IAE link {j + 1} (mean ± sd)' for j in range(3)]
    rows = []
    for name in result['settings']['scenarios']:
        for case in ('nominal', 'uncertain'):
            for mode, entry in result['modes'].items():
                s = entry['summary'][name][case]
                rows.append([name, case, mode] + [_cell(s, j) for j in range(3)])
            rows.append([name, case, 'ranking'] + result['ranking'][name][case])
    return markdown_table(head, rows)


def _run(args):
    from puma_fuzzy_ctc.tuning.studies import (StudySettings, lyapunov_tables_study,
                                               table2_study)
    out = output_directory(args.out)
    settings = StudySettings(seeds=tuple(args.seeds), population=args.population,
                             generations=args.generations, b=args.b, draws=args.draws,
                             draw_seed=args.draw_seed, pd_box=args.pd_box).validate()

    def progress(text):
        print(f'  {text} ...', file=sys.stderr, flush=True)

    if args.study == 'lyapunov-tables':
        result = lyapunov_tables_study(settings, progress=progress)
        text = tables_markdown(result)
    elif args.study == 'table2':
        result = table2_study(settings, modes=tuple(args.modes), progress=progress)
        text = table2_markdown(result)
        _write_best_gains(out / 'table2_gains.yaml', result)
    elif args.study == 'robustness':
        result = _robustness(args, progress)
        text = robustness_markdown(result)
    elif args.study == 'mismatch':
        result, text = _mismatch(args, progress)
    else:
        result = _effort(args, progress)
        text = effort_markdown(result)
    stem = args.study.replace('-', '_')
    print(text)
    (out / f'{stem}.md').write_text(text + '\n')
    (out / f'{stem}.json').write_text(json.dumps(result, indent=1))
    print(f'\nwrote {out / (stem + ".json")} and {out / (stem + ".md")}', file=sys.stderr)
    return 0


def _mismatch(args, progress):
    from puma_fuzzy_ctc.control import default_gains, load_scenario
    from puma_fuzzy_ctc.evaluation.mismatch import mismatch_markdown, mismatch_study
    path = args.gains or str(Path(__file__).resolve().parents[2] / 'docs' / 'tuned_gains.yaml')
    gain_sets = {'default': {m: default_gains(m) for m in MODES},
                 'tuned': _gains_by_mode(path)}
    result = mismatch_study(gain_sets, [load_scenario(s) for s in ('step', 'ramp')],
                            progress=progress)
    result['settings']['gains_file'] = path
    return result, mismatch_markdown(result)


def _gains_by_mode(path):
    from puma_fuzzy_ctc.control import default_gains, load_gains
    if path and not Path(path).is_file():
        raise UserError(f'gains file {path!r} does not exist; run `puma-fuzzy-ctc study '
                        f'table2` (it writes table2_gains.yaml) or drop --gains')
    out = {}
    for mode in MODES:
        out[mode] = default_gains(mode)
        if path:
            try:
                out[mode] = load_gains(path, mode)
            except UserError as exc:
                if 'has no gains for mode' not in str(exc):
                    raise
    return out


def _write_best_gains(path, result):
    import yaml
    best = {}
    for mode, entry in result['modes'].items():
        seed, g = min(entry['gains'].items(), key=lambda kv: kv[1]['cost'])
        best[mode] = {k: g[k] for k in ('kp', 'kd', 'ku')}
        best[mode]['seed'] = int(seed)
    text = yaml.safe_dump({'tuner': 'puma-fuzzy-ctc study table2 (lowest-cost seed per mode)',
                           'settings': result['settings'],
                           'gains': {m: {k: v for k, v in g.items() if k != 'seed'}
                                     for m, g in best.items()},
                           'seeds': {m: g['seed'] for m, g in best.items()}},
                          sort_keys=False)
    path.write_text(text)


def _robustness(args, progress):
    from puma_fuzzy_ctc.control import load_scenario
    from puma_fuzzy_ctc.evaluation.robustness import robustness_table
    from puma_fuzzy_ctc.simulation.drive import DEFAULT_SUBSTEPS
    gains = _gains_by_mode(args.gains)
    if progress:
        progress('simulating the conditions')
    rows = robustness_table(gains, [load_scenario(s) for s in ('step', 'ramp')],
                            noise_seeds=tuple(args.noise_seeds))
    return {'settings': {'gains_file': args.gains or None,
                         'gains': {m: g.to_dict() for m, g in gains.items()},
                         'noise_seeds': list(args.noise_seeds), 'scenarios': ['step', 'ramp'],
                         'plant': 'nominal constants, closed form behind the drive',
                         'substeps': DEFAULT_SUBSTEPS},
            'rows': rows}


def robustness_markdown(result):
    """Render the robustness table: IAE per link per condition and mode (mean ± sd)."""
    from puma_fuzzy_ctc.evaluation.tables import markdown_table
    head = ['scenario', 'condition', 'mode'] + [f'IAE link {j + 1}' for j in range(3)] \
        + ['IAE sum']
    rows = []
    for r in result['rows']:
        cells = [f'{m:.4g}' + (f' ± {s:.1g}' if r['runs'] > 1 else '')
                 for m, s in zip(r['iae_mean'], r['iae_std'])]
        rows.append([r['scenario'], r['condition'], r['mode']] + cells
                    + [f'{sum(r["iae_mean"]):.4g}' + (' (diverged)' if r['diverged'] else '')])
    return markdown_table(head, rows)


def _effort(args, progress):
    from puma_fuzzy_ctc.control import load_scenario
    from puma_fuzzy_ctc.evaluation.effort import equal_effort
    gains = _gains_by_mode(args.gains)
    out = {'settings': {'gains_file': args.gains or None,
                        'gains': {m: g.to_dict() for m, g in gains.items()},
                        'effort': 'sqrt(sum over links of RMS torque^2), N m; target: pd',
                        'scale': 'pd: Kp, Kd x c; fuzzy: Ku x c'}, 'scenarios': {}}
    for name in ('step', 'ramp'):
        if progress:
            progress(f'{name}: scaling to equal effort')
        out['scenarios'][name] = equal_effort(load_scenario(name), MODES, gains)
    return out


def effort_markdown(result):
    """Render the equal-effort table: scale, effort and IAE per link of each mode."""
    from puma_fuzzy_ctc.evaluation.tables import markdown_table
    head = ['scenario', 'mode', 'effort at own gains [N m]', 'scale c', 'effort [N m]'] \
        + [f'IAE link {j + 1}' for j in range(3)] + ['IAE sum']
    rows = []
    for name, res in result['scenarios'].items():
        for mode, m in res['modes'].items():
            if m['c'] is None:
                lo, hi = m['reachable']
                rows.append([name, mode, f'{m["own"]:.4g}', '-',
                             f'unreachable ({lo:.4g}..{hi:.4g})', '-', '-', '-', '-'])
                continue
            iae = m['metrics']['iae']
            rows.append([name, mode, f'{m["own"]:.4g}', f'{m["c"]:.4g}', f'{m["effort"]:.4g}']
                        + [f'{x:.4g}' for x in iae] + [f'{sum(iae):.4g}'])
    return markdown_table(head, rows)
