"""``puma-fuzzy-ctc tune``: tune a mode's gains (prisoner's-dilemma game or DE) to a YAML."""

from puma_fuzzy_ctc.errors import UserError

__all__ = ['add_parser']


def _positive_int(text):
    import argparse
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected an integer, got {text!r}') from None
    if value < 1:
        raise argparse.ArgumentTypeError(f'expected an integer >= 1, got {value}')
    return value


def add_parser(sub):
    p = sub.add_parser(
        'tune', help="tune a mode's gains with the prisoner's-dilemma game (or DE)",
        description="Tune Kp, Kd, Ku of one mode by the spatial prisoner's-dilemma game "
                    '(docs/tuning.md) or by differential evolution on the same cost and '
                    'budget (population x generations candidate evaluations), and write a '
                    'gains file that the controller node (gains_file) and '
                    '`compare --gains` read.')
    p.add_argument('--mode', choices=('pd', 'flc', 'lyapunov'), default='lyapunov',
                   help='controller mode to tune (default: lyapunov)')
    p.add_argument('--population', type=_positive_int, default=64,
                   help='lattice sites / DE population; pd-game needs rows x cols with both '
                        '>= 3 (default: 64 = 8 x 8)')
    p.add_argument('--generations', type=_positive_int, default=30,
                   help='generations, the initial population included (default: 30)')
    p.add_argument('--seed', type=int, default=0, help='random seed (default: 0)')
    p.add_argument('--out', default='gains.yaml', help='output YAML (default: gains.yaml)')
    p.add_argument('--method', choices=('pd-game', 'de'), default='pd-game',
                   help="pd-game: prisoner's-dilemma game; de: scipy differential_evolution "
                        '(default: pd-game)')
    p.add_argument('--update', choices=('fuzzy', 'max'), default=None,
                   help='strategy update of pd-game: the fuzzy winning-possibility model '
                        "(the paper's) or MAX payoff, under which b makes no difference "
                        '(default: fuzzy)')
    p.add_argument('--b', type=float, default=1.9,
                   help='temptation b of the payoff matrix [[1, 0], [b, 0]]; the paper gives '
                        'no value, and only the fuzzy update depends on it (default: 1.9)')
    p.add_argument('--duration', type=float, default=4.0,
                   help='length of the step and ramp runs, s (default: 4)')
    p.add_argument('--scenarios', nargs='+', default=['step', 'ramp'],
                   help='scenarios of the cost (default: step ramp)')
    p.add_argument('--params', default=None,
                   help='parameter set of the plant (default: armstrong1986)')
    p.add_argument('--uncertain', type=int, default=1,
                   help='seeded uncertain plant draws in the cost; > 1 makes it a Monte '
                        'Carlo cost (default: 1)')
    p.add_argument('--plant-seed', type=int, default=0,
                   help='seed of the uncertain draws (default: 0)')
    p.add_argument('--no-nominal', action='store_true',
                   help='leave the nominal plant out of the cost')
    p.add_argument('--sat-allow', type=float, default=0.5,
                   help='torque saturation allowed per joint and run before the penalty, s '
                        '(default: 0.5)')
    p.add_argument('--sigma', type=float, nargs=2, default=(0.3, 0.02),
                   metavar=('START', 'END'),
                   help='pd-game perturbation width in decades, first and last generation '
                        '(default: 0.3 0.02)')
    p.add_argument('--rules', default='', metavar='FILE',
                   help='rule file replacing the fuzzy mode\'s table (`puma-fuzzy-ctc rules '
                        '--yaml` prints one)')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    from puma_fuzzy_ctc.cli._cluster_args import add_cluster_arguments
    add_cluster_arguments(p, "the population's simulations")
    p.set_defaults(func=_run)


def _run(args):
    from pathlib import Path

    import numpy as np

    from puma_fuzzy_ctc import tuning

    if args.method == 'de' and args.update is not None:
        raise UserError('--update applies to --method pd-game only; drop it for de')
    update = args.update or tuning.DEFAULT_UPDATE
    if not (np.isfinite(args.duration) and args.duration > 0):
        raise UserError(f'--duration must be > 0 s; got {args.duration}')
    # fail before the first simulation, not after the tuning
    if args.method == 'pd-game':
        tuning.lattice_shape(args.population)
    out_dir = Path(args.out).parent
    if not out_dir.is_dir():
        raise UserError(f'cannot write {args.out!r}: directory {str(out_dir)!r} does not '
                        f'exist')
    cost = tuning.TuningCost(args.mode, scenarios=tuple(args.scenarios),
                             duration=args.duration, params=args.params,
                             nominal=not args.no_nominal, uncertain=args.uncertain,
                             plant_seed=args.plant_seed, sat_allow=args.sat_allow,
                             rules=args.rules or None)
    from puma_fuzzy_ctc.cli._cluster_args import cluster_from_args
    with cluster_from_args(args) as cluster:
        cost.cluster = cluster
        return _tune_and_write(args, cost, update)


def _tune_and_write(args, cost, update):
    """Tune with ``cost`` (its cluster started), write the gains file, print the summary."""
    import sys

    import numpy as np

    from puma_fuzzy_ctc import tuning
    from puma_fuzzy_ctc.control.laws import default_gains
    bar = None
    if not args.no_progress:
        from tqdm import tqdm
        bar = tqdm(total=args.generations, desc=f'tune {args.mode} ({args.method})',
                   unit='gen', file=sys.stderr)

    def progress(generation, best):
        bar.set_postfix_str(f'best cost {best:.5g}')
        bar.update(generation - bar.n)

    callback = None if bar is None else progress
    try:
        result = tuning.tune(args.mode, population=args.population,
                             generations=args.generations, seed=args.seed,
                             method=args.method, update=update, cost=cost, b=args.b,
                             sigma=tuple(args.sigma), callback=callback)
    finally:
        if bar is not None:
            bar.close()
    kp, kd, ku = default_gains(args.mode).as_arrays()
    n_eval, n_runs, n_calls = cost.n_evaluations, cost.n_runs, cost.n_calls
    default_cost = float(cost({'kp': kp[None], 'kd': kd[None], 'ku': ku[None]})[0])
    cost.n_evaluations, cost.n_runs, cost.n_calls = n_eval, n_runs, n_calls
    arguments = {k: (list(v) if isinstance(v, tuple) else v) for k, v in vars(args).items()
                 if k not in ('func', 'command')}
    arguments['update'] = update
    tuning.write_gains_yaml(args.out, result, default_cost=default_cost,
                            command={'command': 'tune', 'arguments': arguments})
    g = result.gains
    print(f'{args.mode} {args.method}: best cost {result.cost:.6g} (initial population best '
          f'{result.initial_best:.6g}, default gains {default_cost:.6g}) after '
          f'{result.n_simulations} simulations ({result.n_runs} runs) in '
          f'{result.wall_time:.1f} s')
    print(f'kp {np.round(g.kp, 4).tolist()} kd {np.round(g.kd, 4).tolist()} '
          f'ku {np.round(g.ku, 4).tolist()} -> {args.out}')
    if result.cost > default_cost:
        # the search starts from a random population, not from the defaults: a small budget
        # can end above them, and a user must not load such gains unknowingly
        print(f'warning: the tuned gains cost more than the hand-set defaults '
              f'({result.cost:.6g} > {default_cost:.6g}); raise --population or '
              f'--generations, or keep the defaults', file=sys.stderr)
    return 0
