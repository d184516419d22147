"""
Regenerate the tuning study of docs/tuning.md: PD game vs DE vs the hand-set defaults.

Run ``python -m puma_fuzzy_ctc.tuning.study --out-dir docs`` (defaults: seeds 0-9, every
mode, the game with the fuzzy update (the default of `tune`) and with MAX payoff, and
differential evolution, population 36, 16 generations, 4 s runs, 200 Monte Carlo draws). It
writes ``tuning_study.json`` (every result with its seed, settings, the commit and the
machine), ``tuning_tables.md`` (the tables of docs/tuning.md: mean, seed spread and a paired
Wilcoxon signed-rank test and paired t-test of each game variant against DE per mode),
``figures/tuning_convergence.png`` and ``tuned_gains.yaml`` (each mode's best run of the
default variant, a gains file for the controller's ``gains_file`` and ``compare --gains``).
Results are saved after every run, so an interrupted study keeps what it finished.
"""

import argparse
import json
from pathlib import Path
import sys
import time

import numpy as np

from puma_fuzzy_ctc.control.laws import Gains, MODES, default_gains
from puma_fuzzy_ctc.machine import load_average, machine_details, source_commit
from puma_fuzzy_ctc.tuning.cost import TuningCost, robustness
from puma_fuzzy_ctc.tuning.search import DEFAULT_UPDATE, tune

__all__ = ['VARIANTS', 'LABELS', 'run_study', 'paired_test',
           'tables', 'tuned_gains_file', 'plot_convergence', 'main']

#: variant -> (method, update, b); the game's b is 1.9 unless a variant says otherwise.
VARIANTS = {'fuzzy': ('pd-game', 'fuzzy', 1.9), 'max': ('pd-game', 'max', 1.9),
            'de': ('de', 'max', 1.9), 'fuzzy-b1.2': ('pd-game', 'fuzzy', 1.2),
            'fuzzy-b5': ('pd-game', 'fuzzy', 5.0)}
LABELS = {'fuzzy': 'PD game (fuzzy update, b = 1.9)', 'max': 'PD game (MAX payoff)',
          'de': 'differential evolution', 'fuzzy-b1.2': 'PD game (fuzzy update, b = 1.2)',
          'fuzzy-b5': 'PD game (fuzzy update, b = 5)', 'default': 'hand-set defaults'}
#: the variant whose best runs go into ``tuned_gains.yaml``: `tune`'s default
DEFAULT_VARIANT = DEFAULT_UPDATE


def _save(path, data):
    path.write_text(json.dumps(data, indent=1) + '\n')


def _load(out_dir):
    path = Path(out_dir) / 'tuning_study.json'
    try:
        return json.loads(path.read_text())
    except OSError as exc:
        raise SystemExit(f'cannot read {str(path)!r}: {exc.strerror}; run the study first')


def _tune_one(mode, var, seed, cost, population, generations):
    method, update, b = VARIANTS[var]
    r = tune(mode, population=population, generations=generations, seed=seed, method=method,
             update=update, b=b, cost=cost)
    return {'seed': int(seed), 'cost': r.cost, 'initial_best': r.initial_best,
            'n_simulations': r.n_simulations, 'n_runs': r.n_runs,
            'wall_time_s': round(r.wall_time, 3), 'gains': r.gains.to_dict(),
            'history': [float(h) for h in r.history]}


def _robustness(data, mode, variants, mc, mc_seed, duration, log):
    rob = {'default': (default_gains(mode), None)}
    for var in variants:
        best = min(data['runs'][mode][var], key=lambda e: e['cost'])
        rob[var] = (Gains.from_dict(best['gains']), best['seed'])
    data['robustness'][mode] = {}
    for label, (gains, seed) in rob.items():
        out = robustness(mode, gains, n=mc, seed=mc_seed, duration=duration)
        entry = {k: v for k, v in out.items() if k != 'costs'}
        if seed is not None:
            entry['from_seed'] = seed
        data['robustness'][mode][label] = entry
        log(f'{mode:8s} robustness {label:10s}: mean {out["mean"]:.5g} p95 {out["p95"]:.5g}')


def run_study(out_dir, seeds=tuple(range(10)), modes=MODES, variants=('fuzzy', 'max', 'de'),
              population=36, generations=16, duration=4.0, mc=200, mc_seed=1, log=print,
              command=None):
    """Run every (mode, variant, seed) tuning and the Monte Carlo robustness check."""
    out_dir = Path(out_dir)
    raw_path = out_dir / 'tuning_study.json'
    data = {'settings': {'seeds': list(seeds), 'modes': list(modes),
                         'variants': {v: dict(zip(('method', 'update', 'b'), VARIANTS[v]))
                                      for v in variants},
                         'population': population, 'generations': generations,
                         'duration': duration, 'monte_carlo': mc, 'mc_seed': mc_seed,
                         'budget': f'{population} x {generations} = '
                                   f'{population * generations} candidate evaluations'},
            'command': command, 'source': source_commit(), 'machine': machine_details(),
            'runs': {}, 'default': {}, 'robustness': {}}
    t_start = time.perf_counter()
    for mode in modes:
        cost = TuningCost(mode, duration=duration)
        data['settings'].setdefault('cost', cost.settings())
        kp, kd, ku = default_gains(mode).as_arrays()
        data['default'][mode] = float(cost({'kp': kp[None], 'kd': kd[None],
                                            'ku': ku[None]})[0])
        data['runs'][mode] = {}
        for var in variants:
            data['runs'][mode][var] = []
            for seed in seeds:
                entry = _tune_one(mode, var, seed, cost, population, generations)
                data['runs'][mode][var].append(entry)
                log(f"{mode:8s} {var:10s} seed {seed}: cost {entry['cost']:.5g} "
                    f"({entry['n_simulations']} sims, {entry['wall_time_s']:.1f} s)")
                _save(raw_path, data)
        if mc > 0:
            _robustness(data, mode, variants, mc, mc_seed, duration, log)
        _save(raw_path, data)
    data['total_wall_time_s'] = round(time.perf_counter() - t_start, 1)
    data['machine']['load_average_end'] = load_average()
    _save(raw_path, data)
    return data


def paired_test(game, de, names=('variant', 'reference')):
    """
    Compare two methods' best costs over the same seeds, paired by seed.

    Parameters
    ----------
    game, de : sequence of float
        Best cost per seed, the same seeds in the same order.
    names : (str, str)
        How the verdict names the two (``game`` first).

    Returns
    -------
    dict
        ``n``; ``mean_diff`` (game - DE) and ``rel_diff`` (over DE's mean); ``spread``, the
        larger of the two methods' standard deviations over the seeds (ddof 1); the
        Wilcoxon signed-rank test (``wilcoxon_w``, ``wilcoxon_p``, two-sided, exact for
        small n) and the paired t-test (``t``, ``t_p``, two-sided); ``wins`` (seeds where
        the game is lower); ``verdict``: ``tie`` when the Wilcoxon p is >= 0.05, else which
        method is lower (issue 22: the paired test alone decides; the spread is reported,
        not used); ``paired``: the `evaluation.paired.paired_verdict` object.

    """
    from puma_fuzzy_ctc.evaluation.paired import MIN_PAIRS, paired_verdict
    from scipy import stats
    game, de = np.asarray(game, dtype=float), np.asarray(de, dtype=float)
    diff = game - de
    spread = float(max(game.std(ddof=1), de.std(ddof=1)))
    w = stats.wilcoxon(game, de)
    t = stats.ttest_rel(game, de)
    mean_diff = float(diff.mean())
    if diff.size < MIN_PAIRS:
        paired, verdict = None, f'none (fewer than {MIN_PAIRS} seeds)'
    else:
        paired = paired_verdict(names[0], names[1], game, de)
        verdict = {'~': 'tie', '<': f'{names[0]} lower', '>': f'{names[1]} lower'}[
            paired['verdict']]
    return {'n': int(diff.size), 'mean_diff': mean_diff,
            'rel_diff': mean_diff / float(de.mean()), 'spread': spread,
            'wilcoxon_w': float(w.statistic), 'wilcoxon_p': float(w.pvalue),
            't': float(t.statistic), 't_p': float(t.pvalue),
            'wins': int(np.sum(diff < 0)), 'verdict': verdict, 'paired': paired}


def _cost_table(data):
    s = data['settings']
    src = data.get('source') or {}
    lines = [f"Budget per run: {s['budget']}; {len(s['seeds'])} seeds {s['seeds']}; "
             f"{s['duration']} s step and ramp runs, nominal plant plus one seeded uncertain "
             f"draw (plant seed {s['cost']['plant_seed']}); measured at commit "
             f"{(src.get('commit') or 'unknown')[:7]}.", '',
             '| mode | method | best cost: mean +/- sd over seeds | median [min, max] | '
             'simulations | wall time per run, s (median) |',
             '|---|---|---|---|---|---|']
    for mode, runs in data['runs'].items():
        lines.append(f"| {mode} | {LABELS['default']} | {data['default'][mode]:.4f} | - | 1 "
                     f"| - |")
        for var, entries in runs.items():
            c = np.array([e['cost'] for e in entries])
            wall = np.median([e['wall_time_s'] for e in entries])
            sims = sorted({e['n_simulations'] for e in entries})
            sd = c.std(ddof=1) if c.size > 1 else float('nan')
            lines.append(f"| {mode} | {LABELS[var]} | {c.mean():.4f} +/- {sd:.4f} | "
                         f"{np.median(c):.4f} [{c.min():.4f}, {c.max():.4f}] | "
                         f"{', '.join(map(str, sims))} | {wall:.1f} |")
    return lines


def _paired_rows(runs, mode, reference, variants):
    ref = {e['seed']: e['cost'] for e in runs[reference]}
    rows = []
    for var in variants:
        pairs = [(e['cost'], ref[e['seed']]) for e in runs[var] if e['seed'] in ref]
        if len(pairs) < 2:
            continue
        r = paired_test(*zip(*pairs), names=(var, reference))
        rows.append(f"| {mode} | {LABELS[var]} | {LABELS[reference]} | {r['mean_diff']:+.4f} "
                    f"({100 * r['rel_diff']:+.1f} %) | {r['spread']:.4f} | {r['wins']} of "
                    f"{r['n']} | {r['wilcoxon_w']:.0f}, {r['wilcoxon_p']:.3g} | "
                    f"{r['t']:+.2f}, {r['t_p']:.3g} | {r['verdict']} |")
    return rows


def _paired_table(data):
    lines = ['', 'Paired by seed (same cost, same initial population, same budget): '
                 'difference = variant - reference; spread = the larger standard deviation '
                 'over seeds (reported, not used); tie when the Wilcoxon p >= 0.05 '
                 '(exact, two-sided), else the lower one is named.', '',
             '| mode | variant | reference | mean difference (relative) | spread | seeds '
             'lower | Wilcoxon W, p | paired t, p | verdict |',
             '|---|---|---|---|---|---|---|---|---|']
    for mode, runs in data['runs'].items():
        if 'de' in runs:
            lines += _paired_rows(runs, mode, 'de', [v for v in runs if v != 'de'])
        if 'fuzzy' in runs:
            others = [v for v in runs if v.startswith('fuzzy-') or v == 'max']
            lines += _paired_rows(runs, mode, 'fuzzy', others)
    return lines


def _robustness_table(data):
    s = data['settings']
    if not data['robustness']:
        return []
    lines = ['', f"Robustness: cost (step + ramp ITAE sum, penalties included) on "
                 f"{s['monte_carlo']} Monte Carlo plant draws (ParameterSet.sample("
                 f"{s['mc_seed']}, {s['monte_carlo']})); tuned gains are each method's "
                 f"best run over the seeds.", '',
             '| mode | gains | tuned on seed | MC mean | MC 95th percentile | MC max | '
             'draws with divergence |', '|---|---|---|---|---|---|---|']
    for mode, rob in data['robustness'].items():
        for label, e in rob.items():
            lines.append(f"| {mode} | {LABELS[label]} | {e.get('from_seed', '-')} | "
                         f"{e['mean']:.4f} | {e['p95']:.4f} | {e['max']:.4f} | "
                         f"{e['diverged']} |")
    return lines


def tables(data):
    """Markdown tables of the study: costs, the paired tests against DE, robustness."""
    return '\n'.join(_cost_table(data) + _paired_table(data) + _robustness_table(data))


def tuned_gains_file(data, variant=DEFAULT_VARIANT):
    """Return a gains file (`control.load_gains` format): each mode's best ``variant`` run."""
    from puma_fuzzy_ctc.tuning.gains_file import gains_document
    gains, source = {}, {}
    for mode, runs in data['runs'].items():
        if variant not in runs:
            continue
        best = min(runs[variant], key=lambda e: e['cost'])
        gains[mode] = best['gains']
        method, update, b = VARIANTS[variant]
        source[mode] = {'method': method, 'update': update, 'b': b, 'seed': best['seed'],
                        'cost': best['cost'], 'default_gains_cost': data['default'][mode]}
    return gains_document(gains, source=source, settings=data['settings'],
                          study_source=data.get('source'))


def plot_convergence(data, path):
    """Best cost so far against simulations spent: median over seeds, min-max band."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    modes = list(data['runs'])
    fig, axes = plt.subplots(1, len(modes), figsize=(4.2 * len(modes), 3.6), squeeze=False)
    colours = {'max': 'C0', 'fuzzy': 'C2', 'de': 'C3', 'fuzzy-b1.2': 'C1',
               'fuzzy-b5': 'C4'}
    pop = data['settings']['population']
    for ax, mode in zip(axes[0], modes):
        for var, entries in data['runs'][mode].items():
            h = np.array([e['history'] for e in entries])
            x = pop * np.arange(1, h.shape[1] + 1)
            ax.plot(x, np.median(h, axis=0), color=colours[var], label=LABELS[var])
            ax.fill_between(x, h.min(axis=0), h.max(axis=0), color=colours[var], alpha=0.15)
        ax.axhline(data['default'][mode], color='k', ls='--', lw=1, label=LABELS['default'])
        ax.set_yscale('log')
        ax.set_title(mode)
        ax.set_xlabel('simulations (candidate evaluations)')
        ax.grid(True, which='both', alpha=0.3)
    axes[0][0].set_ylabel('best cost so far (ITAE sum, rad s$^2$)')
    axes[0][-1].legend(fontsize=8)
    fig.suptitle(f"Convergence, median and range over seeds {data['settings']['seeds']}",
                 fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    p = argparse.ArgumentParser(prog='python -m puma_fuzzy_ctc.tuning.study',
                                description=__doc__.strip().splitlines()[0])
    p.add_argument('--out-dir', default='docs')
    p.add_argument('--seeds', type=int, nargs='+', default=list(range(10)))
    p.add_argument('--modes', nargs='+', choices=MODES, default=list(MODES))
    p.add_argument('--variants', nargs='+', choices=tuple(VARIANTS),
                   default=['fuzzy', 'max', 'de'])
    p.add_argument('--population', type=int, default=36)
    p.add_argument('--generations', type=int, default=16)
    p.add_argument('--duration', type=float, default=4.0)
    p.add_argument('--mc', type=int, default=200,
                   help='Monte Carlo draws of the robustness check (0: none)')
    p.add_argument('--mc-seed', type=int, default=1)
    p.add_argument('--report-only', action='store_true',
                   help='only redo the tables and the figure from tuning_study.json')
    args = p.parse_args(argv)
    out_dir = Path(args.out_dir)
    if not out_dir.is_dir():
        p.error(f'--out-dir {str(out_dir)!r} is not a directory')
    if args.report_only:
        data = _load(out_dir)
    else:
        command = 'python -m puma_fuzzy_ctc.tuning.study ' + ' '.join(
            sys.argv[1:] if argv is None else argv)
        data = run_study(out_dir, args.seeds, args.modes, args.variants, args.population,
                         args.generations, args.duration, args.mc, args.mc_seed,
                         log=lambda m: print(m, flush=True), command=command)
    text = tables(data)
    (out_dir / 'tuning_tables.md').write_text(text + '\n')
    if any(DEFAULT_VARIANT in runs for runs in data['runs'].values()):
        from puma_fuzzy_ctc.tuning.gains_file import dump_gains_yaml
        (out_dir / 'tuned_gains.yaml').write_text(dump_gains_yaml(tuned_gains_file(data)))
    plot_convergence(data, out_dir / 'figures' / 'tuning_convergence.png')
    print(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
