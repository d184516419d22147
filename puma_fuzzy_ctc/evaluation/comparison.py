"""
The paper's comparison: PD-CTC, FLCTC and Lyapunov FLCTC on step and ramp references.

Each runs with the nominal plant and with an uncertain plant (a seeded draw within the +/- ranges),
optionally over a Monte Carlo batch of draws.
"""

from dataclasses import dataclass, field

import numpy as np

from puma_fuzzy_ctc.control import MODES, TORQUE_LIMITS, default_gains, load_gains
from puma_fuzzy_ctc.control.gains import gains_file_modes
from puma_fuzzy_ctc.control.modes import FUZZY_MODES, LAWS
from puma_fuzzy_ctc.control.rules import load_rule_table
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.model.params import load_parameter_set
from puma_fuzzy_ctc.control.reference import load_scenario
from puma_fuzzy_ctc.simulation.simulate import DEFAULT_DT, DEFAULT_SUBSTEPS, simulate
from puma_fuzzy_ctc.simulation.tick import check_tick
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.machine import software_versions, source_commit

__all__ = ['ComparisonConfig', 'run_comparison', 'CASES']

CASES = ('nominal', 'uncertain')


@dataclass(frozen=True)
class ComparisonConfig:
    """Every setting of a comparison run (written into its JSON output)."""

    modes: tuple = MODES
    scenarios: tuple = ('step', 'ramp')
    parameter_set: str = 'armstrong1986'
    draw_seed: int = 1
    monte_carlo: int = 0
    monte_carlo_seed: int = 2
    gains_file: str = ''
    duration: float = 0.0  # 0: each scenario's own duration
    dt: float = DEFAULT_DT
    substeps: int = DEFAULT_SUBSTEPS
    torque_limits: tuple = TORQUE_LIMITS
    scenario_file: str = ''
    rules_file: str = ''    # replaces the table of the fuzzy mode `rules_mode` only
    rules_mode: str = 'lyapunov'   # the mode a rules_file is for
    model_free: bool = False
    slope_match: str = 'axis'   # where the fuzzy defaults' Ku matches pd (control/gains.py)
    engine: str = 'closed_form'     # the plant's engine (simulation/stepper.py ENGINES)

    def validate(self):
        for mode in self.modes:
            if mode not in LAWS:
                raise UserError(f'unknown mode {mode!r}; choose from {", ".join(LAWS)}')
        if self.rules_mode not in FUZZY_MODES:
            raise UserError(f'a rule file is for one of the fuzzy modes '
                            f'{", ".join(FUZZY_MODES)}; got --rules-mode {self.rules_mode!r}')
        if not self.modes or not self.scenarios:
            raise UserError('give at least one mode and one scenario')
        if self.monte_carlo < 0 or self.monte_carlo > 100000:
            raise UserError(f'--monte-carlo must be between 0 and 100000; got '
                            f'{self.monte_carlo}')
        check_tick(self.dt, self.substeps, prefix='--')
        if self.duration < 0:
            raise UserError(f'--duration must be > 0; got {self.duration}')
        return self


@dataclass
class ComparisonResult:
    config: ComparisonConfig
    gains: dict
    draw: np.ndarray
    nominal: np.ndarray
    runs: dict = field(default_factory=dict)        # (scenario, case, mode) -> SimResult
    metrics: dict = field(default_factory=dict)     # (scenario, case, mode) -> metrics
    monte_carlo: dict = field(default_factory=dict)  # (scenario, mode) -> {metric: stats}
    scenarios: dict = field(default_factory=dict)


def _gains_for(config, rules):
    """Gains from the file where it has the mode; else defaults (Ku from the custom table)."""
    have = gains_file_modes(config.gains_file) if config.gains_file else ()
    gains = {}
    for mode in config.modes:
        table = rules if mode == config.rules_mode else None
        gains[mode] = (load_gains(config.gains_file, mode) if mode in have else
                       default_gains(mode, config.slope_match, table))
    return gains


def _step_metrics(scn, res):
    start = scn.q0  # a step at t = 0 has a single knot: the start pose is the scenario's
    target = scn.reference.positions[-1]
    kind = 'step' if scn.kind == 'step' else None
    return tracking_metrics(res.t, res.q, res.q_ref, res.tau, res.torque_limits, kind=kind,
                            start=start, target=target)


def run_comparison(config, progress=None, cluster=None):
    """
    Run the comparison described by ``config``.

    Parameters
    ----------
    config : ComparisonConfig
        Every setting of the run.
    progress : callable, optional
        Called with a short text before each simulation batch.
    cluster : evaluation.cluster.Cluster, optional
        Where the Monte Carlo draws run, in chunks (default in process; the numbers are
        bit-identical either way).

    Returns
    -------
    ComparisonResult

    """
    from puma_fuzzy_ctc.evaluation.cluster import Cluster
    config.validate()
    cluster = cluster or Cluster()
    pset = load_parameter_set(config.parameter_set)
    draw = pset.sample(config.draw_seed)
    rules = load_rule_table(config.rules_file) if config.rules_file else None
    gains = _gains_for(config, rules)
    result = ComparisonResult(config, gains, draw, pset.values.copy())
    plants = np.stack([pset.values, draw])  # batch axis: nominal, uncertain
    for name in config.scenarios:
        scn = load_scenario(name, path=config.scenario_file or None,
                            duration=config.duration or None)
        result.scenarios[name] = scn
        for mode in config.modes:
            if progress:
                progress(f'{name} {mode}')
            law = {'rules': rules if mode == config.rules_mode else None,
                   'model_free': config.model_free, 'engine': config.engine}
            res = simulate(scn, mode, gains=gains[mode], plant=plants, model=pset.values,
                           torque_limits=config.torque_limits, dt=config.dt,
                           substeps=config.substeps, **law)
            met = _step_metrics(scn, res)
            for c, case in enumerate(CASES):
                result.runs[name, case, mode] = _select(res, c)
                result.metrics[name, case, mode] = {k: v[c] for k, v in met.items()}
            if config.monte_carlo:
                if progress:
                    progress(f'{name} {mode} monte carlo x{config.monte_carlo}')
                result.monte_carlo[name, mode] = _monte_carlo(config, scn, mode, gains[mode],
                                                              pset, law, cluster)
    return result


def _mc_task(task):
    """Worker task: the step metrics and divergences of one chunk of Monte Carlo draws."""
    config, scn, mode, gains, plants, model, law = task
    mc = simulate(scn, mode, gains=gains, plant=plants, model=model,
                  torque_limits=config.torque_limits, dt=config.dt, substeps=config.substeps,
                  **law)
    return _step_metrics(scn, mc), mc.diverged


def _monte_carlo(config, scn, mode, gains, pset, law, cluster):
    """Mean and 95th percentile of every metric over the draws (chunks on the cluster)."""
    from puma_fuzzy_ctc.evaluation.cluster import chunks
    draws = pset.sample(config.monte_carlo_seed, config.monte_carlo)
    parts = chunks(draws.shape[0], cluster.size)
    out = cluster.map(_mc_task, [(config, scn, mode, gains, draws[sl], pset.values, law)
                                 for sl in parts])
    mm = {k: np.concatenate([m[k] for m, _ in out]) for k in out[0][0]}
    stats = {k: {'mean': np.mean(v, axis=0), 'p95': np.percentile(v, 95, axis=0)}
             for k, v in mm.items()}
    stats['diverged'] = int(sum(int(d.sum()) for _, d in out))
    return stats


def _select(res, index):
    """One batch element of a SimResult with batch shape (n,)."""
    from puma_fuzzy_ctc.simulation.simulate import SimResult
    return SimResult(res.t, res.q[index], res.qd[index], res.tau[index], res.q_ref,
                     res.qd_ref, res.qdd_ref, res.diverged[index], res.diverged_at[index],
                     res.torque_limits, dict(res.settings),
                     {name: np.asarray(v)[index] for name, v in res.events.items()})


def result_to_json(result):
    """JSON-ready dict with every setting needed to reproduce ``result``."""
    from puma_fuzzy_ctc.model.params import PARAM_NAMES
    cfg = result.config
    out = {
        'settings': {
            'modes': list(cfg.modes),
            'scenarios': {k: s.to_dict() for k, s in result.scenarios.items()},
            'parameter_set': cfg.parameter_set,
            'engine': cfg.engine,
            'controller_model': dict(zip(PARAM_NAMES, result.nominal.tolist())),
            'uncertain_plant': {'draw_seed': cfg.draw_seed,
                                'distribution': 'uniform within value +/- range',
                                'values': dict(zip(PARAM_NAMES, result.draw.tolist()))},
            'monte_carlo': {'draws': cfg.monte_carlo, 'seed': cfg.monte_carlo_seed},
            'gains': {m: g.to_dict() for m, g in result.gains.items()},
            'gains_file': cfg.gains_file or None,
            'rules_file': cfg.rules_file or None,
            'rules_mode': cfg.rules_mode if cfg.rules_file else None,
            'rules': {m: result.runs[next(iter(result.scenarios)), 'nominal', m]
                      .settings.get('rules') for m in cfg.modes if m != 'pd'},
            'model_free': cfg.model_free,
            'default_gains_slope_match': cfg.slope_match,
            'integrator': 'classical RK4, torque held over each control tick',
            'dt': cfg.dt, 'substeps': cfg.substeps,
            'torque_limits': list(cfg.torque_limits),
            'software': {**software_versions(), 'source': source_commit()},
        },
        'metrics': [],
        'monte_carlo': [],
    }
    for (scn, case, mode), met in result.metrics.items():
        run = result.runs[scn, case, mode]
        out['metrics'].append({
            'scenario': scn, 'plant': case, 'mode': mode,
            'diverged': bool(run.diverged),
            **{k: _jsonable(v) for k, v in met.items()}})
    for (scn, mode), stats in result.monte_carlo.items():
        out['monte_carlo'].append({
            'scenario': scn, 'mode': mode, 'diverged': stats['diverged'],
            **{k: {s: _jsonable(x) for s, x in v.items()} for k, v in stats.items()
               if k != 'diverged'}})
    return out


def _jsonable(v):
    arr = np.asarray(v, dtype=float)
    return [None if not np.isfinite(x) else float(x) for x in arr.ravel()]
