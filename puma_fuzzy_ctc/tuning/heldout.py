"""
Held-out tests of Table 2's tuned gains: references and plants they were not tuned on.

Table 2 tunes and scores on the same step and ramp (1 rad, 0.5 rad/s) with the nominal
plant and one uncertain draw. `heldout_study` takes the per-seed tuned gains of a
``study table2`` result and measures the IAE per link (rad s) on cases none of them saw:

* steps of 0.1, 0.5 and 1.5 rad on every joint (joint 2 upward, as the scenarios);
* a smooth sinusoid ``q = q0 + A (1 - cos(2 pi f t))`` (A = 0.5 rad, f = 0.5 Hz, starting
  at rest), with its exact velocity and acceleration as feed-forward;
* the 1 rad step with every plant constant 30 % above and 30 % below the controller's
  nominal model (a uniformly heavier or lighter arm; the constants are Armstrong's lumped
  inertias and gravity terms, so this scales every mass alike);
* the 1 rad step on the MuJoCo plant compiled from the URDF (issue 21: an engine the law
  does not invert), frictionless and nominal, and the same with a 2.5 kg payload at the
  wrist centre (`simulation.mujoco_engine.MujocoEngine`; the lumped constants have no
  payload term, so the payload needs the URDF's links).

Every pair of modes is judged per case and link with the paired test of
`evaluation.paired` over the tuner seeds (the gains of one seed pair across modes).
"""

from dataclasses import dataclass

import numpy as np

from puma_fuzzy_ctc.control import Gains
from puma_fuzzy_ctc.control.reference import Scenario
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.evaluation.paired import MIN_PAIRS, pairwise_verdicts, ranking_text
from puma_fuzzy_ctc.model.params import DEFAULT_SET, load_parameter_set
from puma_fuzzy_ctc.simulation.simulate import simulate

__all__ = ['CASES', 'SineReference', 'heldout_study']

#: Held-out cases: name -> (reference, size, plant scale of every constant, plant engine,
#: payload kg). The closed-form cases scale Armstrong's constants; the MuJoCo ones run the
#: URDF's links (payload at the wrist centre).
CASES = {'step 0.1 rad': ('step', 0.1, 1.0, 'closed_form', 0.0),
         'step 0.5 rad': ('step', 0.5, 1.0, 'closed_form', 0.0),
         'step 1.5 rad': ('step', 1.5, 1.0, 'closed_form', 0.0),
         'sinusoid 0.5 rad 0.5 Hz': ('sine', 0.5, 1.0, 'closed_form', 0.0),
         'step 1 rad, plant +30 %': ('step', 1.0, 1.3, 'closed_form', 0.0),
         'step 1 rad, plant -30 %': ('step', 1.0, 0.7, 'closed_form', 0.0),
         'step 1 rad, MuJoCo plant': ('step', 1.0, 1.0, 'mujoco', 0.0),
         'step 1 rad, MuJoCo plant, 2.5 kg payload': ('step', 1.0, 1.0, 'mujoco', 2.5)}
_CASE_KEYS = ('reference', 'size', 'plant_scale', 'engine', 'payload_kg')
DIRECTION = np.array([1.0, -1.0, 1.0])   # joint 2 upward, as config/scenarios.yaml


@dataclass(frozen=True)
class SineReference:
    """``q0 + A d (1 - cos(w t))`` per joint (direction ``d``), with exact derivatives."""

    q0: tuple
    amplitude: float
    frequency: float

    def sample(self, t):
        """Return ``(q_d, q_d', q_d'')`` at times ``t`` (shape (T,)), each (T, 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))[:, None]
        w = 2.0 * np.pi * self.frequency
        a = self.amplitude * DIRECTION
        return (np.asarray(self.q0) + a * (1.0 - np.cos(w * t)), a * w * np.sin(w * t),
                a * w * w * np.cos(w * t))

    def to_dict(self):
        """Return the reference's settings, for writing into results."""
        return {'kind': 'sine', 'q0': list(self.q0), 'amplitude': self.amplitude,
                'frequency': self.frequency, 'direction': DIRECTION.tolist()}


def _scenario(kind, size, duration):
    if kind == 'step':
        spec = {'kind': 'step', 'start': [0.0] * 3, 'target': (size * DIRECTION).tolist(),
                'duration': duration}
        return Scenario.from_dict(f'step {size}', spec)
    ref = SineReference((0.0, 0.0, 0.0), size, 0.5)
    return Scenario('sine', 'sine', ref.to_dict(), ref, np.zeros(3), duration)


def _engines():
    """Return the MuJoCo engine of each case that has one (compiled once per study)."""
    from puma_fuzzy_ctc.simulation.mujoco_engine import MujocoEngine
    return {name: MujocoEngine(payload=payload) for name, (_, _, _, engine, payload)
            in CASES.items() if engine == 'mujoco'}


def _case_errors(mode, gains, duration, engines):
    pset = load_parameter_set(DEFAULT_SET)
    out = {}
    for name, (kind, size, scale, _, _) in CASES.items():
        res = simulate(_scenario(kind, size, duration), mode, gains=gains,
                       plant=pset.values * scale, model=pset.values,
                       engine=engines.get(name, 'closed_form'))
        if res.diverged:
            raise UserError(f'{mode} diverged on the held-out case {name!r}; its IAE has no '
                            f'paired comparison')
        out[name] = tracking_metrics(res.t, res.q, res.q_ref)['iae'].tolist()
    return out


def heldout_study(table2, test='paired_t', alpha=0.05, duration=5.0):
    """
    Measure a table2 result's per-seed tuned gains on the held-out `CASES`.

    Parameters
    ----------
    table2 : dict
        A ``study table2`` result (its ``modes[m]['gains'][seed]``).
    test : {'wilcoxon', 'paired_t'}
        Paired test of the verdicts (Wilcoxon needs 6 seeds or more).
    alpha : float
        Level of the test.
    duration : float
        Run length of every case, s.

    Returns
    -------
    dict
        ``settings``, ``modes: {mode: {seed: {case: [3 IAE]}}}`` and ``verdicts`` /
        ``ranking``: ``{case: [3 links: verdicts]}``.

    """
    modes = table2.get('modes') or {}
    if not modes:
        raise UserError('the table2 result has no modes; run `puma-fuzzy-ctc study table2`')
    seeds = [str(s) for s in table2['settings']['seeds']]
    if test == 'wilcoxon' and len(seeds) < MIN_PAIRS:
        raise UserError(f'{len(seeds)} tuner seeds are too few for wilcoxon (need '
                        f'{MIN_PAIRS}); use --test paired_t')
    engines = _engines()
    per = {m: {s: _case_errors(m, Gains.from_dict({k: e['gains'][s][k] for k in
                                                   ('kp', 'kd', 'ku')}), duration, engines)
               for s in seeds} for m, e in modes.items()}
    verdicts = {case: [pairwise_verdicts({m: [per[m][s][case][j] for s in seeds]
                                          for m in per}, test, alpha) for j in range(3)]
                for case in CASES}
    return {'settings': {'seeds': seeds, 'test': test, 'alpha': alpha, 'duration': duration,
                         'cases': {k: dict(zip(_CASE_KEYS, v)) for k, v in CASES.items()},
                         'engines': {k: e.to_dict() for k, e in engines.items()},
                         'metric': 'IAE per link, rad s', 'gains': 'table2 per seed',
                         'table2_settings': table2['settings']},
            'modes': per, 'verdicts': verdicts,
            'ranking': {c: [ranking_text(v) for v in links] for c, links in verdicts.items()}}
