"""
The gain search: the prisoner's-dilemma game over gain sets, or differential evolution.

A site of the game's lattice holds a candidate gain set (Kp, Kd and, for the fuzzy modes,
Ku per joint) as a point of a log10 box (`GainSpace`). Its cost is the closed-loop tracking
cost (`puma_fuzzy_ctc.tuning.cost.TuningCost`). In each encounter the lower-cost player
defects and the other cooperates; equal costs, and a player with itself, cooperate. So
``P_i = 1 + b * (neighbours worse than i) + (neighbours as good as i)``. Each site then adopts
the gains of the site chosen by the update rule (`puma_fuzzy_ctc.tuning.game`) and explores
with a multiplicative (log-normal) perturbation whose width shrinks geometrically over the
generations; the best site found so far is kept unperturbed. All of this is our reading of
the paper (shared/spec/control.md, docs/tuning.md). The whole population is simulated in one
batched call per scenario and generation.

`tune(method='de')` runs `scipy.optimize.differential_evolution` on the same cost, from the
same Latin-hypercube initial population, with the same number of candidate evaluations.
"""

from dataclasses import dataclass, field
import time

import numpy as np
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.tuning.cost import TuningCost
from puma_fuzzy_ctc.tuning.game import (NEIGHBOURS, check_update, encounter_strategies,
                                        fuzzy_choice, lattice_shape, max_payoff_choice,
                                        neighbourhood, payoff_matrix, payoff_sums)

__all__ = ['METHODS', 'DEFAULT_UPDATE', 'default_bounds', 'GainSpace', 'TuneResult', 'tune']

METHODS = ('pd-game', 'de')
#: The game's strategy update by default: the paper's fuzzy rule-based update. Under MAX
#: payoff the search is rank-based cellular selection and b plays no part (docs/tuning.md).
DEFAULT_UPDATE = 'fuzzy'


def default_bounds(mode):
    """
    Search bounds ``{gain: (low, high)}`` of ``mode`` (the same for every joint).

    One decade either side of the hand-set defaults (`control.default_gains`). ``pd``: Kp,
    Kd (Ku is unused). Fuzzy modes: the input scalings Kp, Kd and the output scaling Ku.
    ``fgs``: the PD gains Kp, Kd and the gain schedule's input scaling Ku.
    """
    from puma_fuzzy_ctc.control.laws import mode_code
    mode_code(mode)
    if mode == 'pd':
        return {'kp': (10.0, 1000.0), 'kd': (2.0, 200.0)}
    if mode == 'fgs':
        # pd's box for the scheduled gains; the schedule's input scaling Ku (1/rad)
        return {'kp': (10.0, 1000.0), 'kd': (2.0, 200.0), 'ku': (0.4, 40.0)}
    return {'kp': (0.5, 50.0), 'kd': (0.1, 10.0), 'ku': (2.0, 200.0)}


@dataclass(frozen=True)
class GainSpace:
    """
    Log10 search space of one mode's gains.

    A point ``z`` has shape (D,): ``log10`` of Kp (3 joints), Kd (3) and, for the fuzzy
    modes, Ku (3); D is 6 for ``pd`` and 9 otherwise.

    Attributes
    ----------
    mode : str
    bounds : dict
        ``{gain: (low, high)}`` in gain units, the same for every joint.

    """

    mode: str
    bounds: dict

    @classmethod
    def for_mode(cls, mode, bounds=None):
        space = cls(mode, dict(default_bounds(mode) if bounds is None else bounds))
        return space.validate()

    def validate(self):
        from puma_fuzzy_ctc.control.laws import mode_code
        mode_code(self.mode)
        need = ('kp', 'kd') if self.mode == 'pd' else ('kp', 'kd', 'ku')
        if sorted(self.bounds) != sorted(need):
            raise UserError(f'bounds for mode {self.mode!r} must give exactly {list(need)}; '
                            f'got {sorted(self.bounds)}')
        for name, pair in self.bounds.items():
            lo, hi = (float(v) for v in pair)
            if not (0 < lo < hi < np.inf):
                raise UserError(f'bounds of {name} must satisfy 0 < low < high; got {pair}')
        return self

    @property
    def names(self):
        return ('kp', 'kd') if self.mode == 'pd' else ('kp', 'kd', 'ku')

    @property
    def dim(self):
        return 3 * len(self.names)

    @property
    def log_bounds(self):
        """Bounds of ``z``, shape (D, 2)."""
        return np.array([np.log10(self.bounds[n]) for n in self.names for _ in range(3)])

    def gains(self, z):
        """Gains mapping (``kp``, ``kd``, ``ku`` each shape (..., 3)) of points ``z`` (..., D)."""
        z = np.asarray(z, dtype=float)
        g = {n: 10.0 ** z[..., 3 * k:3 * k + 3] for k, n in enumerate(self.names)}
        if 'ku' not in g:
            g['ku'] = np.ones_like(g['kp'])
        return g

    def point(self, gains):
        """Point ``z`` (D,) of a `Gains` (Ku ignored for ``pd``)."""
        arrays = dict(zip(('kp', 'kd', 'ku'), gains.as_arrays()))
        return np.concatenate([np.log10(arrays[n]) for n in self.names])

    def clip(self, z):
        lb = self.log_bounds
        return np.clip(z, lb[:, 0], lb[:, 1])

    def to_dict(self):
        return {n: [float(v) for v in self.bounds[n]] for n in self.names}


@dataclass
class TuneResult:
    """
    Outcome of a tuning run.

    Attributes
    ----------
    mode, method, update : str
    seed : int
    gains : control.Gains
        Best gains found.
    cost : float
        Their cost.
    initial_best : float
        Best cost in the initial population.
    history : ndarray, shape (G,)
        Best cost found so far after each generation (the initial population is the first).
    median_history : ndarray, shape (G,)
        Median cost of each generation's evaluated population.
    n_simulations : int
        Candidate evaluations (each is ``len(plants) x len(scenarios)`` closed-loop runs).
    n_runs, n_calls : int
        Closed-loop runs and batched `simulate` calls.
    wall_time : float
        Seconds.
    settings : dict
        Every setting, the seed included.

    """

    mode: str
    method: str
    update: str
    seed: int
    gains: object
    cost: float
    initial_best: float
    history: np.ndarray
    median_history: np.ndarray
    n_simulations: int
    n_runs: int
    n_calls: int
    wall_time: float
    settings: dict = field(default_factory=dict)


def _initial_population(space, n, rng):
    # Latin hypercube: each coordinate's n strata are each hit once, in random order
    unit = (np.stack([rng.permutation(n) for _ in range(space.dim)], axis=1)
            + rng.random((n, space.dim))) / n
    lb = space.log_bounds
    return lb[:, 0] + unit * (lb[:, 1] - lb[:, 0])


def tune(mode='lyapunov', population=64, generations=30, seed=0, method='pd-game',
         update=DEFAULT_UPDATE, cost=None, bounds=None, b=1.9, sigma=(0.3, 0.02), callback=None,
         de_options=None):
    """
    Tune the gains of ``mode`` with the prisoner's-dilemma game or with DE.

    Parameters
    ----------
    mode : {'pd', 'flc', 'lyapunov'}
        Controller mode whose gains are tuned.
    population : int
        Sites of the lattice (`lattice_shape`), the DE population too.
    generations : int
        Generations including the initial population; the budget is
        ``population * generations`` candidate evaluations for both methods.
    seed : int
        Seeds the initial Latin-hypercube population (shared by both methods), the
        perturbations and the fuzzy draws, or DE's generator.
    method : {'pd-game', 'de'}
        The prisoner's-dilemma game, or differential evolution on the same cost.
    update : {'fuzzy', 'max'}
        Strategy update of the game (``pd-game`` only): the fuzzy winning-possibility
        model (the default, as in the paper) or MAX payoff. Under MAX payoff the result does
        not depend on ``b`` (a payoff ranks a site in its neighbourhood whatever ``b``).
    cost : TuningCost, optional
        Default: ``TuningCost(mode)`` (step and ramp, 4 s, nominal and one seeded
        uncertain plant).
    bounds : dict, optional
        ``{gain: (low, high)}``; default `default_bounds`.
    b : float
        Temptation of the payoff matrix, ``b > 1``. The paper gives it no value; 1.9 is
        ours (inside Nowak and May's chaotic regime 1.8 < b < 2 of the plain game).
    sigma : (float, float)
        Perturbation width in decades (log10 units) at the second and at the last
        generation; it shrinks geometrically in between.
    callback : callable, optional
        ``callback(generation, best_cost)`` after each generation (1-based).
    de_options : dict, optional
        Extra keyword arguments of `scipy.optimize.differential_evolution` (strategy,
        mutation, recombination).

    Returns
    -------
    TuneResult

    """
    from puma_fuzzy_ctc.control.laws import Gains
    population, generations, shape, s0, s1 = _check_options(
        population, generations, method, update, b, sigma)
    space = GainSpace.for_mode(mode, bounds)
    cost = TuningCost(mode) if cost is None else cost
    if cost.mode != mode:
        raise UserError(f'the cost was built for mode {cost.mode!r}, not {mode!r}')
    start = (cost.n_evaluations, cost.n_runs, cost.n_calls)
    rng = np.random.default_rng(seed)
    z0 = _initial_population(space, population, rng)
    t0 = time.perf_counter()
    if method == 'pd-game':
        z, c, hist, med = _pd_game(space, cost, z0, generations, shape, b, s0, s1, update,
                                   rng, callback)
        extra = {'lattice': list(shape), 'b': float(b), 'update': update,
                 'sigma': [s0, s1], 'elitism': 'best site kept unperturbed'}
    else:
        z, c, hist, med, extra = _de(space, cost, z0, generations, seed, callback,
                                     de_options or {})
        update = 'n/a'
    wall = time.perf_counter() - t0
    best = space.gains(z)
    gains = Gains(best['kp'], best['kd'], best['ku'])
    settings = {'mode': mode, 'method': method, 'seed': int(seed), 'population': population,
                'generations': generations, 'bounds': space.to_dict(),
                'initial_population': 'latin hypercube in log10 space', **extra,
                'cost': cost.settings()}
    return TuneResult(mode, method, update, int(seed), gains, float(c), float(hist[0]),
                      np.asarray(hist), np.asarray(med), cost.n_evaluations - start[0],
                      cost.n_runs - start[1], cost.n_calls - start[2], wall, settings)


def _check_options(population, generations, method, update, b, sigma):
    """Validate `tune`'s search options; return them converted, with the lattice shape."""
    if method not in METHODS:
        raise UserError(f'unknown method {method!r}; choose one of {", ".join(METHODS)}')
    check_update(update)
    population, generations = int(population), int(generations)
    if generations < 1:
        raise UserError(f'generations must be >= 1; got {generations}')
    if population < 5:
        raise UserError(f'population must be >= 5; got {population}')
    shape = lattice_shape(population) if method == 'pd-game' else None
    payoff_matrix(b)
    s0, s1 = (float(v) for v in sigma)
    if not (s0 > 0 and s1 > 0):
        raise UserError(f'sigma widths must be > 0; got {sigma}')
    return population, generations, shape, s0, s1


def _pd_game(space, cost, z, generations, shape, b, s0, s1, update, rng, callback):
    nbr = neighbourhood(shape)
    p_max = NEIGHBOURS * float(b)
    c = cost(space.gains(z))
    best = int(np.argmin(c))
    best_z, best_c = z[best].copy(), float(c[best])
    hist, med = [best_c], [float(np.median(c))]
    if callback is not None:
        callback(1, best_c)
    for g in range(1, generations):
        frac = (g - 1) / max(generations - 2, 1)
        width = s0 * (s1 / s0) ** frac
        own, other = encounter_strategies(c, nbr)
        payoff = payoff_sums(own, other, b)
        if update == 'max':
            src = max_payoff_choice(payoff, nbr, tiebreak=c)
        else:
            src = fuzzy_choice(payoff, nbr, rng, p_max, tiebreak=c)
        elite = int(np.argmin(c))
        z_new = space.clip(z[src] + width * rng.standard_normal(z.shape))
        z_new[elite] = z[elite]
        z = z_new
        c = cost(space.gains(z))
        i = int(np.argmin(c))
        if c[i] < best_c:
            best_z, best_c = z[i].copy(), float(c[i])
        hist.append(best_c)
        med.append(float(np.median(c)))
        if callback is not None:
            callback(g + 1, best_c)
    return best_z, best_c, hist, med


def _de(space, cost, z0, generations, seed, callback, options):
    from scipy.optimize import differential_evolution
    state = {'best': np.inf, 'best_z': None, 'gen': 0}
    hist, med = [], []

    def objective(x):
        zs = np.atleast_2d(np.asarray(x).T)
        c = cost(space.gains(zs))
        i = int(np.argmin(c))
        if c[i] < state['best']:
            state['best'], state['best_z'] = float(c[i]), zs[i].copy()
        state['gen'] += 1
        hist.append(state['best'])
        med.append(float(np.median(c)))
        if callback is not None:
            callback(state['gen'], state['best'])
        return c

    opts = {'strategy': 'best1bin', 'mutation': (0.5, 1.0), 'recombination': 0.7}
    opts.update(options)
    res = differential_evolution(objective, space.log_bounds, init=z0,
                                 maxiter=generations - 1, polish=False, vectorized=True,
                                 updating='deferred', rng=np.random.default_rng(seed),
                                 tol=0.0, atol=0.0, **opts)
    extra = {'de': {**{k: (list(v) if isinstance(v, tuple) else v) for k, v in opts.items()},
                    'maxiter': generations - 1, 'polish': False, 'vectorized': True,
                    'updating': 'deferred', 'tol': 0.0, 'init': 'the shared initial population',
                    # scipy counts one "nfev" per vectorized call (= generation)
                    'scipy_vectorized_calls': int(res.nfev), 'message': str(res.message)}}
    return state['best_z'], state['best'], hist, med, extra
