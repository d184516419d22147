"""``puma-fuzzy-ctc compare``: the paper's comparison of the three controllers."""

import json
import sys
from pathlib import Path

from puma_fuzzy_ctc.cli.main import output_directory
from puma_fuzzy_ctc.errors import UserError

__all__ = ['add_parser', 'comparison_table']

_TABLE_METRICS = ('iae', 'itae', 'rms', 'peak', 'final', 'overshoot', 'settling_time',
                  'tau_peak', 'sat_time')
_MC_METRICS = ('iae', 'itae', 'peak', 'final')


def add_parser(sub):
    p = sub.add_parser(
        'compare', help="run the paper's comparison (pd, flc, lyapunov; step, ramp)",
        description='Simulate PD-CTC, FLCTC and Lyapunov FLCTC on the step and ramp '
                    'scenarios with the nominal plant and an uncertain plant (a seeded draw '
                    'within the +/- ranges); print the per-link error table, write JSON and '
                    'PNG figures.')
    p.add_argument('--modes', nargs='+', default=['pd', 'flc', 'lyapunov'],
                   metavar='MODE', help='controllers to compare, of pd flc lyapunov fgs '
                                        '(default: pd flc lyapunov)')
    p.add_argument('--scenarios', nargs='+', default=['step', 'ramp'], metavar='NAME',
                   help='scenarios from config/scenarios.yaml (default: step ramp)')
    p.add_argument('--scenario-file', default='', metavar='YAML',
                   help='another scenario file (same layout as config/scenarios.yaml)')
    p.add_argument('--params', default='armstrong1986', metavar='SET',
                   help='parameter set name or YAML path (default: armstrong1986)')
    p.add_argument('--seed', type=int, default=1,
                   help='seed of the uncertain plant draw (default: 1)')
    p.add_argument('--monte-carlo', type=int, default=0, metavar='N',
                   help='also repeat the uncertain case on N draws; report mean and 95th '
                        'percentile per metric')
    p.add_argument('--mc-seed', type=int, default=2, help='seed of the Monte Carlo draws')
    p.add_argument('--gains', default='', metavar='YAML',
                   help='gains file (the tuner output); modes it lacks use the defaults')
    p.add_argument('--rules', default='', metavar='FILE',
                   help='rule file (see `puma-fuzzy-ctc rules --yaml`) replacing the table '
                        'of the mode --rules-mode only; its default Ku comes from the '
                        "file's own small-signal slope")
    p.add_argument('--rules-mode', choices=('flc', 'lyapunov'), default='lyapunov',
                   help='the fuzzy mode --rules is for (default lyapunov)')
    p.add_argument('--slope-match', choices=('axis', 'diagonal'), default='axis',
                   help="where the fuzzy modes' default Ku matches the pd loop: the slope "
                        'along the axes (opposite-sign quadrants; default) or on the '
                        'same-sign diagonal (4/3 steeper)')
    p.add_argument('--model-free', action='store_true',
                   help='drop the nonlinear term (Coriolis, centrifugal, gravity) from every '
                        "law, keeping the inertia matrix (the paper's \"model free\")")
    p.add_argument('--duration', type=float, default=0.0,
                   help='override the scenarios\' duration, s')
    p.add_argument('--substeps', type=int, default=None,
                   help='RK4 steps per 1 ms control tick (default: 1, see docs/design.md)')
    p.add_argument('--engine', default='closed_form', choices=('closed_form', 'mujoco'),
                   help='the plant\'s engine: closed_form (default) or mujoco (MuJoCo from '
                        'urdf/puma560.urdf; the draws then vary only its motor inertias)')
    p.add_argument('--json', default='', metavar='PATH',
                   help='write every setting and metric here (default: OUT/comparison.json)')
    p.add_argument('--out', default='results/compare', metavar='DIR',
                   help='directory for the figures and outputs (default: results/compare)')
    p.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    from puma_fuzzy_ctc.cli._cluster_args import add_cluster_arguments
    add_cluster_arguments(p, 'the Monte Carlo draws')
    p.set_defaults(func=_run)


def comparison_table(result):
    """Markdown table: one row per scenario, plant, mode and link."""
    from puma_fuzzy_ctc.evaluation.tables import metric_table
    return metric_table(result.metrics.items(), ('scenario', 'plant', 'mode'), _TABLE_METRICS)


def monte_carlo_table(result):
    """Markdown table of Monte Carlo mean and 95th percentile of IAE, ITAE, peak and final."""
    from puma_fuzzy_ctc.evaluation.tables import metric_table
    return metric_table(result.monte_carlo.items(), ('scenario', 'mode'), _MC_METRICS,
                        stats=('mean', 'p95'))


def _run(args):
    from puma_fuzzy_ctc.evaluation.comparison import (ComparisonConfig, result_to_json,
                                                      run_comparison)
    from puma_fuzzy_ctc.simulation.simulate import DEFAULT_SUBSTEPS

    out = output_directory(args.out)
    if args.gains and not Path(args.gains).is_file():
        raise UserError(f'gains file {args.gains!r} does not exist; run '
                        f'"puma-fuzzy-ctc tune --out {args.gains}" or drop --gains')
    config = ComparisonConfig(
        modes=tuple(args.modes), scenarios=tuple(args.scenarios), parameter_set=args.params,
        draw_seed=args.seed, monte_carlo=args.monte_carlo, monte_carlo_seed=args.mc_seed,
        gains_file=args.gains, duration=args.duration,
        substeps=DEFAULT_SUBSTEPS if args.substeps is None else args.substeps,
        scenario_file=args.scenario_file, rules_file=args.rules, rules_mode=args.rules_mode,
        model_free=args.model_free, slope_match=args.slope_match, engine=args.engine)

    def progress(text):
        print(f'  simulating {text} ...', file=sys.stderr, flush=True)

    from puma_fuzzy_ctc.cli._cluster_args import cluster_from_args
    with cluster_from_args(args) as cluster:
        result = run_comparison(config, progress=progress, cluster=cluster)
    table = comparison_table(result)
    print(table)
    md = ['# Comparison', '', f'Plant engine: {config.engine}.', '', table]
    if result.monte_carlo:
        mc = monte_carlo_table(result)
        print()
        print(f'Monte Carlo over {config.monte_carlo} uncertain draws '
              f'(seed {config.monte_carlo_seed}):')
        print(mc)
        md += ['', f'## Monte Carlo, {config.monte_carlo} draws', '', mc]
    (out / 'comparison.md').write_text('\n'.join(md) + '\n')
    json_path = Path(args.json) if args.json else out / 'comparison.json'
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(result_to_json(result), indent=1))
    written = [json_path, out / 'comparison.md']
    if not args.no_plots:
        from puma_fuzzy_ctc.evaluation.plots import plot_errors, plot_tracking
        for scn in config.scenarios:
            for case in ('nominal', 'uncertain'):
                runs = {m: result.runs[scn, case, m] for m in config.modes}
                title = f'{scn} reference, {case} plant'
                written.append(plot_tracking(out / f'{scn}_{case}_tracking.png', runs, title))
                written.append(plot_errors(out / f'{scn}_{case}_error.png', runs,
                                           f'{title}: error per link'))
    print(f'\nwrote {len(written)} files to {out}' + (f' and {json_path}' if args.json else ''),
          file=sys.stderr)
    return 0
