"""
The tuner's cost: a closed-loop tracking cost of gain candidates, evaluated in batches.

`TuningCost` simulates every candidate against a nominal plant and seeded uncertain draws on
the step and ramp scenarios and scores each run by its ITAE plus a penalty for sustained
torque saturation (`itae_and_saturation`); `robustness` scores one gain set on Monte Carlo
plant draws with the same run cost. The cost is ours, not the paper's (docs/tuning.md).
"""

import numpy as np
from puma_fuzzy_ctc.errors import UserError

__all__ = ['itae_and_saturation', 'TuningCost', 'robustness']


def itae_and_saturation(res):
    """
    ITAE and time in saturation per joint, shape (..., 3) each, of a `SimResult`.

    The same trapezoid ITAE and zero-order-hold saturation time as
    `metrics.tracking_metrics` (test_cost.py checks it), computed in one weighted sum
    over time instead of the full metric set: a quarter of the tuner's time went there.
    """
    t = res.t - res.t[0]
    dt = np.diff(t)
    w = np.zeros_like(t)
    w[:-1] += 0.5 * dt
    w[1:] += 0.5 * dt
    itae = np.einsum('...tj,t->...j', np.abs(res.q_ref - res.q), w * t)
    lim = res.torque_limits * (1.0 - 1e-9)
    sat = np.einsum('...tj,t->...j', (np.abs(res.tau[..., :-1, :]) >= lim).astype(float), dt)
    return itae, sat


class TuningCost:
    """
    Closed-loop tracking cost of gain candidates, evaluated in batches.

    For each scenario and plant a run costs ``sum_j ITAE_j`` (rad s^2) plus
    ``sat_weight * sum_j max(0, sat_time_j - sat_allow)`` (sustained torque saturation),
    and a diverged run costs ``divergence_cost * (2 - t_div / T)`` instead (so an earlier
    divergence is worse). A candidate's cost sums over the scenarios the nominal plant's
    run cost plus the mean over the uncertain plants' run costs.

    Parameters
    ----------
    mode : {'pd', 'flc', 'lyapunov'}
    scenarios : sequence of str
        Scenario names of ``config/scenarios.yaml``.
    duration : float
        Run length, s.
    params : str or ParameterSet
        Parameter set of the nominal plant and of the uncertainty ranges.
    nominal : bool
        Include the nominal plant.
    uncertain : int
        Number of fixed seeded draws within the +/- ranges (``ParameterSet.sample(
        plant_seed, uncertain)``); 1 by default, more for a Monte Carlo cost.
    plant_seed : int
        Seed of the uncertain draws.
    sat_allow, sat_weight : float
        Saturation allowance per joint and run (s) and penalty weight (rad s^2 per s).
    divergence_cost : float
    substeps : int
        RK4 steps per 1 ms tick. 1 by default: the torque is held over the tick and the
        plant alone is not stiff, so one RK4 step changes the cost by < 1e-9 relative to
        the simulator's default 4 (docs/tuning.md), at a quarter of the price.
    max_batch : int
        Most closed-loop runs per `simulate` call (memory bound: each run keeps its
        trajectories); below it a generation is one call per scenario.
    rules : None, str, Path or array_like, shape (7, 7)
        Rule table of the fuzzy modes (a rule file, see `control.rules`); ``None``: the
        mode's own table.
    cluster : evaluation.cluster.Cluster, optional
        Where a population's candidates are simulated: split into one chunk per worker
        (the costs are bit-identical to in process; default in process).

    Attributes
    ----------
    n_evaluations : int
        Candidates evaluated so far (the simulation budget's unit).
    n_runs : int
        Closed-loop runs so far (candidates x plants x scenarios).
    n_calls : int
        Batched `simulate` calls so far.

    """

    def __init__(self, mode, scenarios=('step', 'ramp'), duration=4.0, params=None,
                 nominal=True, uncertain=1, plant_seed=0, sat_allow=0.5, sat_weight=10.0,
                 divergence_cost=1e3, substeps=1, max_batch=4096, rules=None, cluster=None):
        from puma_fuzzy_ctc.control.laws import mode_code
        from puma_fuzzy_ctc.model.params import DEFAULT_SET, load_parameter_set
        from puma_fuzzy_ctc.control.reference import load_scenario
        from puma_fuzzy_ctc.control.rules import resolve_rules
        mode_code(mode)
        self.mode = mode
        self.rules = None if rules is None else resolve_rules(rules, mode)
        if not scenarios:
            raise UserError('the cost needs at least one scenario')
        self.scenarios = [load_scenario(s, duration=duration) for s in scenarios]
        self.duration = float(duration)
        pset = load_parameter_set(DEFAULT_SET if params is None else params)
        self.params_name = pset.name
        uncertain = int(uncertain)
        if uncertain < 0 or (uncertain == 0 and not nominal):
            raise UserError('the cost needs the nominal plant or at least one uncertain draw')
        plants, weights = [], []
        if nominal:
            plants.append(pset.values[None])
            weights.append([1.0])
        if uncertain:
            plants.append(pset.sample(int(plant_seed), uncertain))
            weights.append(np.full(uncertain, 1.0 / uncertain))
        self.plants = np.concatenate(plants)
        self.weights = np.concatenate(weights)
        self.nominal = bool(nominal)
        self.uncertain = uncertain
        self.plant_seed = int(plant_seed)
        self.sat_allow = float(sat_allow)
        self.sat_weight = float(sat_weight)
        self.divergence_cost = float(divergence_cost)
        from puma_fuzzy_ctc.simulation.tick import check_tick
        _, self.substeps = check_tick(1e-3, substeps)   # the one check (a one-line error)
        self.max_batch = int(max_batch)
        self.n_evaluations = 0
        self.n_runs = 0
        self.n_calls = 0
        self.cluster = cluster

    def __getstate__(self):
        # a cost sent to a worker runs in process there (a Dask client does not pickle)
        state = dict(self.__dict__)
        state['cluster'] = None
        return state

    def settings(self):
        """Every setting of the cost (written into the tuner's output)."""
        return {
            'mode': self.mode, 'scenarios': [s.name for s in self.scenarios],
            'duration': self.duration, 'params': self.params_name, 'nominal': self.nominal,
            'uncertain': self.uncertain, 'plant_seed': self.plant_seed,
            'sat_allow': self.sat_allow, 'sat_weight': self.sat_weight,
            'divergence_cost': self.divergence_cost, 'substeps': self.substeps,
            'dt': 1e-3, 'metric': 'sum over joints of ITAE (rad s^2)',
            'rules': None if self.rules is None else self.rules.tolist(),
        }

    def run_costs(self, gains, plants):
        """
        Cost of every (candidate, plant, scenario) run.

        Parameters
        ----------
        gains : mapping
            ``kp``, ``kd``, ``ku`` each shape (N, 3).
        plants : ndarray, shape (P, 34)
            Plant parameter vectors, one row per plant.

        Returns
        -------
        ndarray, shape (N, P, S)

        """
        from puma_fuzzy_ctc.simulation.simulate import simulate
        kp, kd, ku = (np.asarray(gains[k], dtype=float).reshape(-1, 3)
                      for k in ('kp', 'kd', 'ku'))
        n, n_plants = kp.shape[0], plants.shape[0]
        out = np.empty((n, n_plants, len(self.scenarios)))
        chunk = max(1, self.max_batch // n_plants)
        for s, scenario in enumerate(self.scenarios):
            for lo in range(0, n, chunk):
                sl = slice(lo, min(n, lo + chunk))
                res = simulate(scenario, self.mode,
                               gains={'kp': kp[sl, None], 'kd': kd[sl, None],
                                      'ku': ku[sl, None]},
                               plant=plants[None], substeps=self.substeps,
                               duration=self.duration, rules=self.rules)
                itae, sat_time = itae_and_saturation(res)
                run = (itae.sum(-1) + self.sat_weight
                       * np.maximum(sat_time - self.sat_allow, 0.0).sum(-1))
                late = np.where(res.diverged, res.diverged_at, self.duration) / self.duration
                out[sl, :, s] = np.where(res.diverged, self.divergence_cost * (2.0 - late),
                                         run)
                self.n_calls += 1
                self.n_runs += res.diverged.size
        return out

    def _parallel_run_costs(self, gains, plants):
        """`run_costs` with the candidates split over the cluster's workers."""
        from puma_fuzzy_ctc.evaluation.cluster import chunks
        arrays = {k: np.asarray(gains[k], dtype=float).reshape(-1, 3)
                  for k in ('kp', 'kd', 'ku')}
        parts = chunks(arrays['kp'].shape[0], self.cluster.size)
        tasks = [(self, {k: v[sl] for k, v in arrays.items()}, plants) for sl in parts]
        out = np.concatenate(self.cluster.map(_chunk_run_costs, tasks))
        self.n_calls += len(parts) * len(self.scenarios)
        self.n_runs += out.size
        return out

    def __call__(self, gains):
        """Cost of N candidates (``kp``, ``kd``, ``ku`` each shape (N, 3)); shape (N,)."""
        if self.cluster is not None and self.cluster.parallel:
            runs = self._parallel_run_costs(gains, self.plants)
        else:
            runs = self.run_costs(gains, self.plants)
        self.n_evaluations += runs.shape[0]
        return np.einsum('nps,p->n', runs, self.weights)


def _chunk_run_costs(task):
    """Worker task: `TuningCost.run_costs` of one chunk of candidates."""
    cost, gains, plants = task
    return cost.run_costs(gains, plants)


def robustness(mode, gains, n=200, seed=1, scenarios=('step', 'ramp'), duration=4.0,
               params=None, **cost_options):
    """
    Cost of one gain set on ``n`` Monte Carlo plant draws.

    Parameters
    ----------
    mode : str
        Controller mode of the gains.
    gains : Gains
        The gain set to score.
    n : int
        Number of draws, ``ParameterSet.sample(seed, n)``.
    seed : int
        Seed of the draws.
    scenarios, duration, params, cost_options
        As for `TuningCost` (the run cost is the same; each draw's cost sums the
        scenarios).

    Returns
    -------
    dict
        ``costs`` (n,), ``mean``, ``p95``, ``max``, ``diverged`` (count of draws with a
        diverged run), ``seed``, ``n``.

    """
    from puma_fuzzy_ctc.model.params import DEFAULT_SET, load_parameter_set
    cost = TuningCost(mode, scenarios=scenarios, duration=duration, params=params,
                      nominal=True, uncertain=0, **cost_options)
    pset = load_parameter_set(DEFAULT_SET if params is None else params)
    draws = pset.sample(int(seed), int(n))
    kp, kd, ku = gains.as_arrays()
    runs = cost.run_costs({'kp': kp[None], 'kd': kd[None], 'ku': ku[None]}, draws)[0]
    per_draw = runs.sum(-1)
    return {'costs': per_draw, 'mean': float(per_draw.mean()),
            'p95': float(np.percentile(per_draw, 95)), 'max': float(per_draw.max()),
            'diverged': int(np.sum(per_draw >= cost.divergence_cost)), 'seed': int(seed),
            'n': int(n)}
