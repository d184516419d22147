"""
Seeded studies of tuned controllers: the admissible Lyapunov tables, and the paper's Table 2.

Both studies tune gains with the prisoner's-dilemma game (`tuning.search.tune`, the
default fuzzy update) for several tuner seeds, then measure the error per link (IAE, rad s)
of each tuned gain set on the step and ramp scenarios, with the nominal plant and as the
mean over seeded uncertain draws. They report the mean and the spread (sample standard
deviation) over the tuner seeds, and judge every pair of methods per scenario, plant case
and link with a paired two-sided test over the seeds (`evaluation.paired`; the runs pair
by tuner seed): one verdict object per pair, no chaining of neighbours.

* `lyapunov_tables_study`: the four tables that meet the Lyapunov condition
  (`control.lyapunov.ADMISSIBLE_TABLES`) in the ``lyapunov`` mode, with the default gains
  and with gains tuned for each table (issue 9, part 4).
* `table2_study`: the three modes, each with its own tuned gains: the paper's Table 2 in
  its shape, error per link, step and ramp, with and without uncertainty, and the per-link
  ranking (issue 9, part 6).

Every setting and seed is returned with the results (`StudySettings.to_dict`).
"""

from dataclasses import asdict, dataclass, field

import numpy as np

from puma_fuzzy_ctc.control import MODES, default_gains, load_scenario
from puma_fuzzy_ctc.control.lyapunov import ADMISSIBLE_TABLES, admissible_table
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.evaluation.paired import MIN_PAIRS, TESTS, pairwise_verdicts, ranking_text
from puma_fuzzy_ctc.model.params import DEFAULT_SET, load_parameter_set
from puma_fuzzy_ctc.simulation.simulate import simulate
from puma_fuzzy_ctc.tuning.boxes import AT_BOUND_MARGIN, at_bound, start_boxes_from
from puma_fuzzy_ctc.tuning.boxes import widened as _widened
from puma_fuzzy_ctc.tuning.cost import TuningCost
from puma_fuzzy_ctc.tuning.search import DEFAULT_UPDATE, default_bounds, tune

__all__ = ['StudySettings', 'link_errors', 'tuned_gains', 'lyapunov_tables_study',
           'table2_study', 'verdicts', 'rankings', 'reverdict', 'at_bound', 'CASES',
           'AT_BOUND_MARGIN', 'start_boxes_from']

#: Plant cases of the tables: the nominal plant and the mean over uncertain draws.
CASES = ('nominal', 'uncertain')
PD_BOXES = ('default', 'matched')


def _bounds(mode, settings):
    """Search box of ``mode`` (None: the tuner's default)."""
    if mode != 'pd' or settings.pd_box == 'default':
        return None
    from puma_fuzzy_ctc.control.slopes import axis_slope
    from puma_fuzzy_ctc.control.fuzzy import standard_table
    fuzzy = default_bounds('flc')
    g = axis_slope(standard_table())
    return {'kp': (g * fuzzy['ku'][0] * fuzzy['kp'][0], g * fuzzy['ku'][1] * fuzzy['kp'][1]),
            'kd': (g * fuzzy['ku'][0] * fuzzy['kd'][0], g * fuzzy['ku'][1] * fuzzy['kd'][1])}


@dataclass(frozen=True)
class StudySettings:
    """Every setting of a study (written into its output)."""

    seeds: tuple = tuple(range(8))
    population: int = 36
    generations: int = 20
    b: float = 1.9
    update: str = DEFAULT_UPDATE
    tune_duration: float = 4.0
    scenarios: tuple = ('step', 'ramp')
    draws: int = 20
    draw_seed: int = 2
    params: str = DEFAULT_SET
    #: paired test of the verdicts (`evaluation.paired.TESTS`) and its level
    test: str = 'wilcoxon'
    alpha: float = 0.05
    #: 'default': `search.default_bounds`; 'matched': pd's box widened to the linearised
    #: gains the fuzzy modes' box reaches (1.5 Ku Kp, 1.5 Ku Kd), so no mode is boxed in
    pd_box: str = 'default'
    #: rounds of box opening (0: none): after each round, every bound a tuned gain of any
    #: seed lies within `AT_BOUND_MARGIN` of is moved out by ``open_factor`` and every seed
    #: of that mode is tuned again; the last round's box and flags are written out
    open_rounds: int = 0
    open_factor: float = 4.0
    #: ``{mode: {gain: [low, high]}}``: the box a mode's first round searches instead of
    #: its default (`start_boxes_from`: the last boxes of an earlier table2 result, so a
    #: larger budget starts where the earlier one ended its widening)
    start_boxes: dict = field(default_factory=dict)

    def validate(self):
        if self.pd_box not in PD_BOXES:
            raise UserError(f'unknown pd box {self.pd_box!r}; choose one of '
                            f'{", ".join(PD_BOXES)}')
        if not self.seeds:
            raise UserError('give at least one tuner seed')
        if self.generations < 1:
            raise UserError(f'--generations must be >= 1; got {self.generations}')
        if self.draws < 1:
            raise UserError(f'--draws must be >= 1; got {self.draws}')
        if self.open_rounds < 0 or not self.open_factor > 1:
            raise UserError(f'--open-rounds must be >= 0 and --open-factor > 1; got '
                            f'{self.open_rounds}, {self.open_factor}')
        if self.test not in TESTS:
            raise UserError(f'unknown test {self.test!r}; choose one of {", ".join(TESTS)}')
        return self

    def to_dict(self):
        out = asdict(self)
        out['seeds'] = list(self.seeds)
        out['scenarios'] = list(self.scenarios)
        out['metric'] = 'IAE per link, rad s; uncertain = mean over the draws'
        out['uncertain_draws'] = (f'ParameterSet.sample({self.draw_seed}, {self.draws}), '
                                  f'uniform within value +/- range')
        out['pd_bounds'] = _bounds('pd', self) or 'tuning.default_bounds'
        out['verdict_rule'] = (f'{self.test}, two-sided, alpha {self.alpha}, paired by tuner '
                               f'seed, every pair on its own; lower IAE is better')
        return out


def link_errors(mode, gains, settings, rules=None):
    """
    IAE per link of one gain set on every scenario, nominal and over the uncertain draws.

    Returns
    -------
    dict
        ``{scenario: {'nominal': [3 floats], 'uncertain': [3 floats]}}``.

    """
    pset = load_parameter_set(settings.params)
    plants = np.concatenate([pset.values[None], pset.sample(settings.draw_seed,
                                                            settings.draws)])
    out = {}
    for name in settings.scenarios:
        scn = load_scenario(name)
        res = simulate(scn, mode, gains=gains, plant=plants, model=pset.values, rules=rules)
        if np.any(res.diverged):
            raise UserError(f'a {mode} run diverged on {name}; the gains are unusable')
        iae = tracking_metrics(res.t, res.q, res.q_ref)['iae']
        out[name] = {'nominal': iae[0].tolist(), 'uncertain': iae[1:].mean(axis=0).tolist()}
    return out


def tuned_gains(mode, seed, settings, rules=None, bounds=None):
    """Tune ``mode`` with the game for one seed (in ``bounds``, default the study's box)."""
    cost = TuningCost(mode, scenarios=settings.scenarios, duration=settings.tune_duration,
                      params=settings.params, rules=rules)
    return tune(mode, population=settings.population, generations=settings.generations,
                seed=seed, update=settings.update, cost=cost, b=settings.b,
                bounds=bounds or _bounds(mode, settings))


def _spread(records):
    """Mean and sample std over seeds of ``{scenario: {case: [3]}}`` records."""
    out = {}
    for name in records[0]:
        out[name] = {}
        for case in CASES:
            arr = np.array([r[name][case] for r in records])
            std = arr.std(axis=0, ddof=1) if len(arr) > 1 else np.zeros(3)
            out[name][case] = {'mean': arr.mean(axis=0).tolist(), 'std': std.tolist()}
    return out


def _tune_task(task):
    """Worker task: `tuned_gains` of one seed."""
    return tuned_gains(*task)


def _errors_task(task):
    """Worker task: `link_errors` of one gain set."""
    return link_errors(*task)


def _tune_seeds(mode, settings, rules, progress, label, bounds, cluster, reuse=None):
    """
    Tune every seed of ``settings`` in ``bounds``, taking those ``reuse`` holds for that box.

    ``reuse``: ``{seed: record}`` (`tuning.seeds_from.reusable_seeds`); a record counts
    only when its box is ``bounds``, since the box is part of what a seed's result depends
    on. Returns one result per seed, in the settings' order, and the seeds taken.
    """
    box = {k: [float(v[0]), float(v[1])] for k, v in bounds.items()}
    taken = {s: r for s, r in (reuse or {}).items() if s in settings.seeds and r.box == box}
    todo = [s for s in settings.seeds if s not in taken]
    if progress:
        sources = {}
        for s, r in sorted(taken.items()):
            sources.setdefault(r.source, []).append(s)
        also = ''.join(f'; seeds {seeds} taken from {source}'
                       for source, seeds in sources.items())
        progress(f'{label}: tuning seeds {todo} ({cluster.to_dict()["where"]}){also}')
    tuned = dict(zip(todo, cluster.map(_tune_task, [(mode, seed, settings, rules, bounds)
                                                    for seed in todo]) if todo else []))
    return [taken[s] if s in taken else tuned[s] for s in settings.seeds], sorted(taken)


def _start_box(mode, settings):
    """Return the first round's box of ``mode``: the study's start box, else the default."""
    if mode in settings.start_boxes:
        return {k: tuple(v) for k, v in settings.start_boxes[mode].items()}
    return _bounds(mode, settings) or default_bounds(mode)


def _tuned_entry(mode, settings, rules, progress, label, cluster=None, reuse=None,
                 reused=None):
    """
    Tune ``mode`` for every seed, opening its box round by round; returns its entry.

    ``reuse``: ``{seed: ReusedSeed}`` taken where their box is the round's; the seeds the
    last round took go into the list ``reused``.
    """
    from puma_fuzzy_ctc.evaluation.cluster import Cluster
    cluster = cluster or Cluster()
    bounds = _start_box(mode, settings)
    boxes = []
    for round_ in range(settings.open_rounds + 1):
        results, taken = _tune_seeds(mode, settings, rules, progress, label, bounds, cluster,
                                     reuse)
        flags = [at_bound(r.gains.to_dict(), bounds) for r in results]
        touched = any(f for per in flags for fl in per.values() for f in fl)
        boxes.append({'bounds': {k: list(v) for k, v in bounds.items()},
                      'any_at_bound': touched})
        if not touched or round_ == settings.open_rounds:
            break
        bounds = _widened(bounds, flags, settings.open_factor)
    if reused is not None:
        reused.extend(taken)
    gains = {int(seed): {**result.gains.to_dict(), 'cost': result.cost, 'at_bound': flag}
             for seed, result, flag in zip(settings.seeds, results, flags)}
    per_seed = cluster.map(_errors_task, [(mode, r.gains, settings, rules) for r in results])
    return {'gains': gains, 'per_seed': per_seed, 'summary': _spread(per_seed),
            'bounds': boxes[-1]['bounds'], 'boxes': boxes}


def lyapunov_tables_study(settings, tables=ADMISSIBLE_TABLES, progress=None, cluster=None):
    """
    Compare the admissible Lyapunov tables per link, default and tuned gains.

    Returns
    -------
    dict
        ``settings`` and ``tables: {name: {'table', 'default', 'tuned'}}``: ``default`` the
        errors with the lyapunov default gains, ``tuned`` the per-seed gains and errors and
        their mean and spread.

    """
    settings.validate()
    out = {'settings': settings.to_dict(), 'tables': {}}
    for name in tables:
        table = admissible_table(name)
        if progress:
            progress(f'{name}: default gains')
        entry = {'table': table.tolist(),
                 'default': link_errors('lyapunov', default_gains('lyapunov', table=table),
                                        settings,
                                        table)}
        entry['tuned'] = _tuned_entry('lyapunov', settings, table, progress, name, cluster)
        out['tables'][name] = entry
    out['verdicts'] = verdicts({n: e['tuned']['per_seed'] for n, e in out['tables'].items()},
                               settings)
    out['ranking'] = rankings(out['verdicts'])
    return out


def verdicts(per_seed_by_name, settings):
    """
    Paired verdicts of every pair of names, per scenario, plant case and link.

    Parameters
    ----------
    per_seed_by_name : dict
        ``{name: [per-seed {scenario: {case: [3 floats]}}]}``, seeds in the same order.
    settings : StudySettings
        Its seeds, test and alpha.

    Returns
    -------
    dict or None
        ``{scenario: {case: [link 1..3: [verdict objects]]}}``; None with fewer seeds than
        the test needs (`evaluation.paired.MIN_PAIRS` for Wilcoxon).

    """
    if settings.test == 'wilcoxon' and len(settings.seeds) < MIN_PAIRS:
        return None
    out = {}
    for name in settings.scenarios:
        out[name] = {}
        for case in CASES:
            out[name][case] = [
                pairwise_verdicts({m: [r[name][case][j] for r in runs]
                                   for m, runs in per_seed_by_name.items()},
                                  settings.test, settings.alpha)
                for j in range(3)]
    return out


def reverdict(result, test='wilcoxon', alpha=0.05):
    """
    Judge an existing table2 or lyapunov-tables result again with ``test`` at ``alpha``.

    The per-seed errors stored in the result are paired by seed as `verdicts` does; the
    result's ``verdicts``, ``ranking`` and ``settings`` (``test``, ``alpha``,
    ``verdict_rule``) are replaced. Returns the result.
    """
    s = result['settings']
    settings = StudySettings(seeds=tuple(s['seeds']), scenarios=tuple(s['scenarios']),
                             test=test, alpha=alpha).validate()
    if 'modes' in result:
        per_seed = {m: e['per_seed'] for m, e in result['modes'].items()}
    else:
        per_seed = {n: e['tuned']['per_seed'] for n, e in result['tables'].items()}
    result['verdicts'] = verdicts(per_seed, settings)
    result['ranking'] = rankings(result['verdicts'])
    s.update({'test': test, 'alpha': alpha,
              'verdict_rule': settings.to_dict()['verdict_rule']})
    return result


def rankings(verdicts_by_scenario):
    """Return each link's verdicts as a sentence (`ranking_text`); None if none."""
    if verdicts_by_scenario is None:
        return None
    return {name: {case: [ranking_text(v) for v in links] for case, links in cases.items()}
            for name, cases in verdicts_by_scenario.items()}


def table2_study(settings, modes=MODES, progress=None, cluster=None, save=None, done=None,
                 reuse=None):
    """
    Measure the paper's Table 2: error per link of each mode with its tuned gains.

    ``done``: tuned entries of modes finished by an earlier run of the same settings (a
    partial file's ``modes``), taken as they are instead of tuned again. ``reuse``:
    ``{mode: {seed: ReusedSeed}}`` (`tuning.seeds_from.reusable_seeds`), seeds tuned by
    earlier runs, taken where their box is the round's; which were taken goes into the
    settings' ``reused_seeds``. Their errors are measured again like every seed's.

    Returns
    -------
    dict
        ``settings``, ``modes: {mode: tuned entry}``, ``verdicts: {scenario: {case:
        [3 lists of verdict objects]}}`` (`verdicts`) and ``ranking``, their sentences.

    """
    settings.validate()
    out = {'settings': settings.to_dict(), 'modes': {}}
    for mode in modes:
        if done and mode in done:
            out['modes'][mode] = done[mode]
            continue
        taken = []
        out['modes'][mode] = _tuned_entry(mode, settings, None, progress, mode, cluster,
                                          (reuse or {}).get(mode), taken)
        if reuse is not None:
            out['settings'].setdefault('reused_seeds', {})[mode] = taken
        if save:
            save(out)   # a long run keeps every mode it finished
    out['verdicts'] = verdicts({m: e['per_seed'] for m, e in out['modes'].items()}, settings)
    out['ranking'] = rankings(out['verdicts'])
    return out
