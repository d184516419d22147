"""
``puma-fuzzy-ctc study``: seeded studies of tuned controllers.

Parsing and file writing only: the studies are `tuning.studies` (tuning and measuring) and
`tuning.reports` (studies of given gains, and the Markdown of every study).
"""

import json
import sys
from pathlib import Path

from puma_fuzzy_ctc.cli.main import output_directory
from puma_fuzzy_ctc.control.modes import LAWS, MODES
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.tuning.reports import (effort_markdown, robustness_markdown,
                                           table2_markdown, tables_markdown)

__all__ = ['add_parser', 'tables_markdown', 'table2_markdown', 'robustness_markdown',
           'effort_markdown']

STUDIES = ('lyapunov-tables', 'table2', 'robustness', 'effort', 'stability', 'heldout',
           'mismatch', 'budget', 'familywise')


#: ``study --help``: what each study does (argparse does not %-format a description).
_DESCRIPTION = ('lyapunov-tables: the four rule tables that meet the Lyapunov condition '
                '(config/rules/), lyapunov mode, default gains and gains tuned per '
                'table. table2: the three modes with their tuned gains, error per link '
                'on step and ramp, nominal and uncertain, with the per-link ranking. '
                'Both tune with the prisoner\'s-dilemma game (fuzzy update) once per '
                'seed and report the mean and the spread over the seeds; table2 also '
                'writes table2_gains.yaml (each mode\'s lowest-cost seed). robustness: '
                'the gains of --gains under joint friction, sensor noise and delay. '
                'effort: the modes scaled to the same RMS torque. stability: from a grid '
                'of initial errors per joint, which runs converge with the torque '
                'limits, each mode. heldout: the per-seed gains of a table2 result '
                '(--from-json) on steps of 0.1, 0.5, 1.5 rad, a sinusoid, a plant '
                '30 % heavier or lighter, and the 1 rad step on the MuJoCo plant '
                'without and with a 2.5 kg payload, with paired verdicts. mismatch: '
                'each mode, default and tuned (--gains, default docs/tuned_gains.yaml) '
                'gains, against the MuJoCo plant with friction, a payload, links off by '
                '30 %. budget: table2 results of growing budget (--results), the '
                'verdicts that change from each budget to the next and whether the '
                'tuned costs still fall. familywise: Holm\'s correction over all the '
                'verdicts of each study result of --results (which verdicts remain when '
                'the study\'s dozens of pairs are judged as one family). Every study '
                'with verdicts writes its own family-wise section too.')


def add_parser(sub):
    p = sub.add_parser(
        'study', help='seeded studies: the admissible Lyapunov tables, the paper\'s Table 2',
        description=_DESCRIPTION)
    p.add_argument('study', choices=STUDIES, help='which study')
    p.add_argument('--seeds', type=int, nargs='+', default=list(range(8)),
                   help='tuner seeds (default: 0..7; the paired Wilcoxon verdicts need at '
                        'least 6)')
    p.add_argument('--test', choices=('wilcoxon', 'paired_t'), default='wilcoxon',
                   help='paired two-sided test of the verdicts (default wilcoxon)')
    p.add_argument('--alpha', type=float, default=0.05, help='level of the test (default 0.05)')
    p.add_argument('--open-rounds', type=int, default=0, metavar='N',
                   help='table2, lyapunov-tables: up to N rounds of widening every bound a '
                        'tuned gain of any seed lies within 2 %% of (x4), re-tuning that mode '
                        '(default 0)')
    p.add_argument('--population', type=int, default=36, help='lattice sites (default 36)')
    p.add_argument('--generations', type=int, default=20, help='generations (default 20)')
    p.add_argument('--b', type=float, default=1.9, help='temptation b (default 1.9)')
    p.add_argument('--modes', nargs='+', default=list(MODES), choices=LAWS, metavar='MODE',
                   help=f'table2: modes to tune; budget: modes whose ranking to follow; of '
                        f'{", ".join(LAWS)} (default: '
                        f'{" ".join(MODES)})')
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
    p.add_argument('--errors', type=float, nargs='+',
                   default=[-2.3, -1.8, -1.2, -0.6, -0.1, 0.0, 0.1, 0.6, 1.2, 1.8, 2.3],
                   help='stability: initial errors of one joint at a time, rad (must hold 0)')
    p.add_argument('--duration', type=float, default=4.0,
                   help='stability: run length, s (default 4)')
    p.add_argument('--from-json', default='', metavar='FILE',
                   help='table2, lyapunov-tables: judge the per-seed errors of an earlier '
                        'result FILE again with --test and --alpha instead of tuning')
    p.add_argument('--boxes-from', default='', metavar='FILE',
                   help="table2, lyapunov-tables: start each mode's search in its last box "
                        "of an earlier table2 result FILE (a smaller budget's) instead of "
                        'its default box')
    p.add_argument('--resume', action='store_true',
                   help='table2: take the modes that OUT/table2.partial.json (a run of the '
                        'same settings that stopped) finished, and tune only the others')
    p.add_argument('--seeds-from', nargs='+', default=[], metavar='FILE',
                   help='table2: take the seeds these table2 results (same budget, same '
                        'box) tuned instead of tuning them again: more seeds for a study')
    p.add_argument('--results', nargs='+', default=[], metavar='FILE',
                   help='budget: table2 result files in order of growing budget; '
                        'familywise: study results with verdicts')
    p.add_argument('--out', default='results/study', metavar='DIR',
                   help='directory for <study>.json and <study>.md (default results/study)')
    from puma_fuzzy_ctc.cli._cluster_args import add_cluster_arguments
    add_cluster_arguments(p, 'the tuner seeds')
    p.set_defaults(func=_run)


def _write_best_gains(path, result):
    """Write a table2 result's gains file (`tuning.reports.best_gains_yaml`)."""
    from puma_fuzzy_ctc.tuning.reports import best_gains_yaml
    Path(path).write_text(best_gains_yaml(result))


def _settings(args):
    from puma_fuzzy_ctc.tuning.studies import StudySettings, start_boxes_from
    boxes = start_boxes_from(_read_result(args.boxes_from)) if args.boxes_from else {}
    return StudySettings(seeds=tuple(args.seeds), population=args.population,
                         generations=args.generations, b=args.b, draws=args.draws,
                         draw_seed=args.draw_seed, pd_box=args.pd_box, test=args.test,
                         alpha=args.alpha, open_rounds=args.open_rounds,
                         start_boxes=boxes).validate()


def _resumed_modes(partial, settings, modes):
    """
    Return (the finished modes of ``partial``, what the result records of it) for --resume.

    The partial file must be a table2 run of the same settings (seeds, budget, boxes, ...;
    where it ran may differ, the numbers do not depend on it).
    """
    if not partial.is_file():
        raise UserError(f'--resume: no {partial} to resume (a stopped table2 run writes it '
                        'in its --out directory); run without --resume')
    data = _read_result(partial)
    theirs = {k: v for k, v in data.get('settings', {}).items()
              if k not in ('cluster', 'boxes_from', 'seeds_from', 'reused_seeds')}
    ours = json.loads(json.dumps(settings.to_dict()))
    differ = sorted(k for k in set(theirs) | set(ours) if theirs.get(k) != ours.get(k))
    if differ or not isinstance(data.get('modes'), dict):
        raise UserError(f'--resume: {partial} was made with other settings '
                        f'({", ".join(differ) or "no modes"}); give the same options, or '
                        'another --out')
    done = {m: e for m, e in data['modes'].items() if m in modes}
    reused = {m: v for m, v in (data['settings'].get('reused_seeds') or {}).items()
              if m in done}
    return done, {'file': str(partial), 'modes': sorted(done),
                  'cluster': data['settings'].get('cluster'), 'reused_seeds': reused}


def _reused_seeds(files, settings):
    """
    Return ``{mode: {seed: ReusedSeed}}`` of the --seeds-from files (`reusable_seeds`).

    A seed that two files hold with other gains is refused: which to take would be a guess.
    """
    from puma_fuzzy_ctc.tuning.seeds_from import reusable_seeds
    out = {}
    for name in files:
        for mode, seeds in reusable_seeds(_read_result(name), settings, name).items():
            mine = out.setdefault(mode, {})
            for seed, rec in seeds.items():
                old = mine.setdefault(seed, rec)
                if (old.gains.to_dict(), old.box) != (rec.gains.to_dict(), rec.box):
                    raise UserError(f'--seeds-from: {mode} seed {seed} is in {old.source} '
                                    f'and {name} with other gains or box; give one of them')
    return out


def _read_result(path):
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise UserError(f'cannot read study result {path!r}: {exc}') from None


#: Options that only some studies read: attribute -> (flag, those studies).
_ONLY_FOR = {'from_json': ('--from-json', ('table2', 'lyapunov-tables', 'heldout')),
             'boxes_from': ('--boxes-from', ('table2', 'lyapunov-tables')),
             'resume': ('--resume', ('table2',)),
             'seeds_from': ('--seeds-from', ('table2',)),
             'results': ('--results', ('budget', 'familywise')),
             'gains': ('--gains', ('robustness', 'effort', 'stability', 'mismatch'))}


def _check_options(args):
    """Raise a one-line UserError for an option the chosen study would ignore."""
    for attr, (flag, studies) in _ONLY_FOR.items():
        if getattr(args, attr) and args.study not in studies:
            raise UserError(f'{flag} goes with {", ".join(studies)}; `study {args.study}` '
                            'does not read it: drop it')
    if args.resume and args.from_json:
        raise UserError('--resume tunes the modes a stopped run left; --from-json tunes '
                        'nothing: give one of them')
    if args.seeds_from and args.from_json:
        raise UserError('--seeds-from takes tuned seeds into a run that tunes; --from-json '
                        'tunes nothing: give one of them')


def _table2(args, out, progress, cluster):
    """Run `study table2` (resumed, with seeds taken from files); returns (result, Markdown)."""
    from puma_fuzzy_ctc.tuning import reports
    from puma_fuzzy_ctc.tuning.studies import table2_study
    partial = out / 'table2.partial.json'
    settings = _settings(args)
    done, resumed = _resumed_modes(partial, settings, args.modes) if args.resume \
        else ({}, None)
    reuse = _reused_seeds(args.seeds_from, settings) if args.seeds_from else None
    result = table2_study(settings, modes=tuple(args.modes), progress=progress,
                          cluster=cluster, done=done, reuse=reuse,
                          save=lambda r: partial.write_text(json.dumps(
                              {**r, 'settings': {**r['settings'],
                                                 'cluster': cluster.to_dict()}},
                              indent=1)))
    if resumed:
        result['settings']['resumed_from'] = resumed
        if resumed['reused_seeds']:     # what the stopped run took for the modes it finished
            result['settings'].setdefault('reused_seeds', {}).update(resumed['reused_seeds'])
    if args.boxes_from:
        result['settings']['boxes_from'] = args.boxes_from
    if args.seeds_from:
        result['settings']['seeds_from'] = list(args.seeds_from)
    _write_best_gains(out / 'table2_gains.yaml', result)
    return result, reports.table2_markdown(result)


def _study(args, out, progress, cluster):
    """Run the chosen study; returns (result, Markdown)."""
    from puma_fuzzy_ctc.tuning import reports
    from puma_fuzzy_ctc.tuning.studies import lyapunov_tables_study, reverdict
    if args.study == 'heldout':
        from puma_fuzzy_ctc.tuning.heldout import heldout_study
        if not args.from_json:
            raise UserError('heldout needs --from-json TABLE2_JSON (a `study table2` result)')
        result = heldout_study(_read_result(args.from_json), args.test, args.alpha)
        return result, reports.heldout_markdown(result)
    if args.study == 'familywise':
        from puma_fuzzy_ctc.tuning.reports import family_wise_study
        if not args.results:
            raise UserError('familywise needs --results FILE ... (study results with verdicts)')
        result = family_wise_study([(f, _read_result(f)) for f in args.results])
        return result, reports.family_wise_markdown(result)
    if args.study == 'budget':
        from puma_fuzzy_ctc.tuning.budget import budget_markdown, budget_study
        result = budget_study([(f, _read_result(f)) for f in args.results], args.modes,
                              args.test, args.alpha)
        return result, budget_markdown(result)
    if args.from_json:
        result = reverdict(_read_result(args.from_json), args.test, args.alpha)
        render = reports.table2_markdown if 'modes' in result else reports.tables_markdown
        return result, render(result)
    if args.study == 'lyapunov-tables':
        result = lyapunov_tables_study(_settings(args), progress=progress, cluster=cluster)
        return result, reports.tables_markdown(result)
    if args.study == 'table2':
        return _table2(args, out, progress, cluster)
    if args.gains and not Path(args.gains).is_file():
        raise UserError(f'gains file {args.gains!r} does not exist; run `puma-fuzzy-ctc study '
                        f'table2` (it writes table2_gains.yaml) or drop --gains')
    if args.study == 'mismatch':
        return _mismatch(args, progress)
    if args.study == 'robustness':
        result = reports.robustness_study(args.gains, args.noise_seeds, progress)
        return result, reports.robustness_markdown(result)
    if args.study == 'effort':
        result = reports.effort_study(args.gains, progress)
        return result, reports.effort_markdown(result)
    result = reports.stability_study(args.gains, args.errors, args.duration, progress)
    return result, reports.stability_markdown(result)


def _run(args):
    _check_options(args)
    out = output_directory(args.out)

    def progress(text):
        print(f'  {text} ...', file=sys.stderr, flush=True)

    from puma_fuzzy_ctc.cli._cluster_args import cluster_from_args
    with cluster_from_args(args) as cluster:
        result, text = _study(args, out, progress, cluster)
    settings = result.setdefault('settings', {})
    if args.from_json:   # re-judged here: where it was tuned is the file's to say
        settings['rejudged_from'] = args.from_json
        settings.setdefault('cluster', {'where': f'not recorded in {args.from_json}'})
    else:
        settings['cluster'] = cluster.to_dict()
    if result.get('verdicts') and args.study != 'heldout':
        from puma_fuzzy_ctc.tuning.reports import verdicts_markdown
        text += '\n\nPaired verdicts (' + result['settings']['verdict_rule'] + '):\n\n' \
            + verdicts_markdown(result['verdicts'])
    if result.get('verdicts'):
        from puma_fuzzy_ctc.evaluation.paired import family_wise
        from puma_fuzzy_ctc.tuning.reports import family_wise_text
        result['family_wise'] = family_wise(result['verdicts'])
        text += '\n\n' + family_wise_text(result['family_wise'])
    stem = args.study.replace('-', '_')
    print(text)
    (out / f'{stem}.md').write_text(text + '\n')
    (out / f'{stem}.json').write_text(json.dumps(result, indent=1))
    print(f'\nwrote {out / (stem + ".json")} and {out / (stem + ".md")}', file=sys.stderr)
    return 0


def _mismatch(args, progress):
    from puma_fuzzy_ctc.control import default_gains, load_scenario
    from puma_fuzzy_ctc.evaluation.mismatch import mismatch_markdown, mismatch_study
    from puma_fuzzy_ctc.tuning.reports import gains_by_mode
    path = args.gains or str(Path(__file__).resolve().parents[2] / 'docs' / 'tuned_gains.yaml')
    gain_sets = {'default': {m: default_gains(m) for m in MODES},
                 'tuned': gains_by_mode(path)}
    result = mismatch_study(gain_sets, [load_scenario(s) for s in ('step', 'ramp')],
                            progress=progress)
    result['settings']['gains_file'] = path
    return result, mismatch_markdown(result)
