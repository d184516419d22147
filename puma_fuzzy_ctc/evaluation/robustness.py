"""
Closed loops under what the model leaves out: joint friction, sensor noise and delay.

A thin study over `simulation.simulate`: each `Perturbation` becomes the drive's options
(Corke's joint friction ``F_j = B_j q'_j + Tc_j tanh(q'_j / COULOMB_EPS)`` inside the RK4,
a command delay of whole ticks) and a `Sensor` (seeded white Gaussian noise on the q and
q' the controller reads); the controller (its nominal model knowing nothing of F) and
everything else are `simulate`'s: 1 kHz, torque held over each tick, the drive's clamp,
hard stops and safe reaction, the drive's RK4 substeps.

Friction values are Corke's PUMA-560 model (Robotics Toolbox ``mdl_puma560``: motor-side
``B``, ``Tc`` and gear ratios ``G``, from Corke and Armstrong-Helouvry 1994) referred to
the links: ``B_link = B G^2``, ``Tc_link = Tc |G|``; config/puma560_real_arm.yaml ships
the same values.
"""

from dataclasses import asdict, dataclass

import numpy as np

from puma_fuzzy_ctc.control import default_gains
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.simulation.drive import COULOMB_EPS, DEFAULT_SUBSTEPS, Drive
from puma_fuzzy_ctc.simulation.sensor import Sensor
from puma_fuzzy_ctc.simulation.simulate import SimResult, simulate

__all__ = ['CORKE_FRICTION', 'COULOMB_EPS', 'Perturbation', 'CONDITIONS',
           'simulate_perturbed', 'robustness_table']

_G = np.array([-62.6111, 107.815, -53.7063])
#: Joint friction referred to the links: viscous B (N m s/rad), Coulomb torque for
#: positive and for negative velocity (N m), from Corke's motor-side values.
CORKE_FRICTION = {
    'B': tuple(float(x) for x in np.array([1.48e-3, 0.817e-3, 1.38e-3]) * _G ** 2),
    'tc_pos': tuple(float(x) for x in np.array([0.395, 0.126, 0.132]) * np.abs(_G)),
    'tc_neg': tuple(float(x) for x in np.array([-0.435, -0.071, -0.105]) * np.abs(_G)),
}


@dataclass(frozen=True)
class Perturbation:
    """
    What the plant and the sensor add to the model.

    Parameters
    ----------
    friction : bool
        Add `CORKE_FRICTION` to the plant.
    noise_q, noise_qd : float
        Standard deviation of the white noise on the measured q (rad) and q' (rad/s).
    delay : int
        Ticks between the controller's command and the drive's applying it (0: none).
    seed : int
        Seed of the noise.

    """

    friction: bool = False
    noise_q: float = 0.0
    noise_qd: float = 0.0
    delay: int = 0
    seed: int = 0

    def __post_init__(self):
        if not (self.noise_q >= 0 and self.noise_qd >= 0):
            raise UserError('noise standard deviations must be >= 0')
        if int(self.delay) != self.delay or not 0 <= self.delay <= 100:
            raise UserError(f'delay must be a whole number of ticks in 0..100; got '
                            f'{self.delay}')

    def to_dict(self):
        out = asdict(self)
        if self.friction:
            out['friction_values'] = {k: list(v) for k, v in CORKE_FRICTION.items()}
            out['coulomb_eps'] = COULOMB_EPS
        return out


#: The robustness table's conditions (noise: a 1e-4 rad encoder and a 0.01 rad/s rate).
CONDITIONS = {
    'none': Perturbation(),
    'friction': Perturbation(friction=True),
    'noise': Perturbation(noise_q=1e-4, noise_qd=1e-2),
    'delay 1 tick': Perturbation(delay=1),
    'delay 2 ticks': Perturbation(delay=2),
    'all (friction, noise, 1 tick)': Perturbation(friction=True, noise_q=1e-4,
                                                  noise_qd=1e-2, delay=1),
}


def _drive(pert):
    """Return the drive of a perturbation: the default one, with Corke's friction and the delay."""
    friction = {}
    if pert.friction:
        friction = {'viscous': CORKE_FRICTION['B'], 'coulomb_pos': CORKE_FRICTION['tc_pos'],
                    'coulomb_neg': tuple(-x for x in CORKE_FRICTION['tc_neg'])}
    return Drive(delay=int(pert.delay), **friction)


def simulate_perturbed(scenario, mode, gains=None, perturbations=(Perturbation(),),
                       plant=None, rules=None, model_free=False, dt=1e-3,
                       substeps=DEFAULT_SUBSTEPS, engine='closed_form'):
    """
    Simulate one controller under a batch of perturbations (one `simulate` run each).

    Parameters
    ----------
    scenario : control.Scenario
        Reference, start pose and duration.
    mode : {'pd', 'flc', 'lyapunov'}
        The controller's mode.
    gains : Gains, optional
        The controller's gains (default: the mode's defaults).
    perturbations : sequence of Perturbation
        One closed-loop run per entry (batch axis of the result).
    plant : None, str or array_like, shape (34,)
        The plant's rigid-body constants (default: nominal).
    rules, model_free
        As for `ComputedTorqueController`.
    dt : float
        Control period, s.
    substeps : int
        RK4 steps per tick (default the drive's).
    engine : {'closed_form', 'mujoco'} or MujocoEngine
        The plant's engine (as `simulate`).

    Returns
    -------
    simulation.simulate.SimResult
        Batch shape ``(len(perturbations),)``; ``settings['perturbations']`` lists them.

    """
    gains = gains if gains is not None else default_gains(mode)
    runs = [simulate(scenario, mode, gains, plant=plant, rules=rules, model_free=model_free,
                     dt=dt, substeps=substeps, drive=_drive(pert), engine=engine,
                     sensor=Sensor(noise_q=pert.noise_q, noise_qd=pert.noise_qd,
                                   seed=int(pert.seed)))
            for pert in perturbations]
    first = runs[0]
    settings = dict(first.settings, perturbations=[p.to_dict() for p in perturbations],
                    gains=gains.to_dict())
    for key in ('drive', 'sensor'):
        settings[key] = [r.settings[key] for r in runs]
    stack = {name: np.stack([getattr(r, name) for r in runs])
             for name in ('q', 'qd', 'tau', 'diverged', 'diverged_at')}
    return SimResult(first.t, stack['q'], stack['qd'], stack['tau'], first.q_ref,
                     first.qd_ref, first.qdd_ref, stack['diverged'], stack['diverged_at'],
                     first.torque_limits, settings,
                     {k: np.stack([r.events[k] for r in runs]) for k in first.events})


def robustness_table(gains, scenarios, conditions=None, noise_seeds=(0, 1, 2), rules=None):
    """
    Measure the IAE per link of each mode's gains under each condition and scenario.

    Parameters
    ----------
    gains : dict
        ``{mode: Gains}``, the controllers under test.
    scenarios : sequence of control.Scenario
        References.
    conditions : dict, optional
        ``{name: Perturbation}`` (default `CONDITIONS`); a condition with noise is run once
        per seed of ``noise_seeds`` and reported as mean and sample std.
    noise_seeds : sequence of int
        Seeds of the sensor noise.
    rules : optional
        Rule table of the fuzzy modes.

    Returns
    -------
    list of dict
        One row per scenario, condition and mode: ``iae_mean``, ``iae_std`` (3 each),
        ``diverged`` (runs), ``perturbation`` (its settings).

    """
    from dataclasses import replace

    from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
    conditions = CONDITIONS if conditions is None else conditions
    rows = []
    for scn in scenarios:
        batch, index = [], []
        for name, pert in conditions.items():
            seeds = noise_seeds if (pert.noise_q or pert.noise_qd) else (pert.seed,)
            for s in seeds:
                batch.append(replace(pert, seed=int(s)))
                index.append(name)
        index = np.array(index)
        for mode, g in gains.items():
            res = simulate_perturbed(scn, mode, g, batch, rules=rules)
            iae = tracking_metrics(res.t, res.q, res.q_ref)['iae']
            for name, pert in conditions.items():
                sel = iae[index == name]
                std = sel.std(axis=0, ddof=1) if len(sel) > 1 else np.zeros(3)
                rows.append({'scenario': scn.name, 'condition': name, 'mode': mode,
                             'iae_mean': sel.mean(axis=0).tolist(), 'iae_std': std.tolist(),
                             'runs': int(len(sel)),
                             'diverged': int(res.diverged[index == name].sum()),
                             'perturbation': pert.to_dict()})
    return rows
