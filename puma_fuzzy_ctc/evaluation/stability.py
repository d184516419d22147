"""
Closed-loop stability estimate with the torque limits: which initial errors converge.

The map check (`control.lyapunov_map`) is a statement about the fuzzy map on a double
integrator; the arm adds the torque limits, the hard stops and the coupling of the links.
`convergence_grid` holds a constant reference at the centre of the joints' ranges and
starts the arm at rest with an initial error on one joint at a time, for each value of a
grid of errors and each mode, and says which runs converge: the final error of every
joint within ``tol`` rad, the arm nearly at rest and no divergence. It is an estimate of
the region of attraction along each joint's axis, not a proof.
"""

import numpy as np

from puma_fuzzy_ctc.control.modes import MODES
from puma_fuzzy_ctc.control.reference import Scenario
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.simulation.simulate import simulate

__all__ = ['HOLD_POSE', 'convergence_grid']

#: The centre of the three joints' ranges (arm up, `model.limits.POSITION_LIMITS`): the
#: pose with the most room for an initial error on every joint.
HOLD_POSE = (0.0, -np.pi / 2, np.pi / 2)


def _hold(duration):
    return Scenario.from_dict('hold', {'kind': 'step', 'start': list(HOLD_POSE),
                                       'target': list(HOLD_POSE), 'duration': duration,
                                       'description': 'hold the centre of the ranges'})


def _run(mode, gains, joint, e0, scenario, tol, rules):
    q0 = np.array(HOLD_POSE)
    q0[joint] -= e0   # e = q_ref - q
    res = simulate(scenario, mode, gains=gains, q0=q0, rules=rules)
    e_end = np.abs(res.q_ref[-1] - res.q[-1])
    rest = np.abs(res.qd[-1])
    converged = bool(not res.diverged and np.all(e_end <= tol) and np.all(rest <= 10 * tol))
    events = {k: int(np.sum(v)) for k, v in res.events.items()}
    return {'e0': float(e0), 'converged': converged, 'final_error': e_end.tolist(),
            'final_rate': rest.tolist(), 'diverged': bool(res.diverged),
            'events': events}


def convergence_grid(gains_by_mode, errors=tuple(np.linspace(-2.0, 2.0, 9)), duration=4.0,
                     tol=1e-3, modes=MODES, rules=None):
    """
    Which initial errors of each joint converge, for each mode, with the torque limits.

    Parameters
    ----------
    gains_by_mode : dict
        ``{mode: Gains}`` (a mode missing here uses its defaults).
    errors : sequence of float
        Initial errors of the one joint moved, rad (the others start at zero error).
    duration : float
        Run length, s.
    tol : float
        Final error bound of every joint, rad (the final rates must be within 10 tol).
    modes : sequence of str
        The modes to run.
    rules : optional
        Rule table of the fuzzy modes (`simulate`).

    Returns
    -------
    dict
        ``settings`` and ``modes: {mode: {joint 1..3: {'runs': [...], 'converged_range':
        [lo, hi] or None, 'all_converged': bool}}}``; ``converged_range`` is the widest
        interval of the grid around 0 whose every run converged.

    """
    errors = [float(e) for e in errors]
    if not errors or not all(np.isfinite(errors)) or 0.0 not in errors:
        raise UserError('the error grid must be finite numbers and hold 0')
    scenario = _hold(duration)
    out = {'settings': {'pose': list(HOLD_POSE), 'errors': errors, 'duration': duration,
                        'tol': tol, 'criterion': f'every joint within {tol} rad of the '
                        f'reference and within {10 * tol} rad/s of rest at the end, no '
                        f'divergence', 'plant': 'nominal (armstrong1986)',
                        'drive': 'default: torque limits and hard stops'},
           'modes': {}}
    for mode in modes:
        gains = gains_by_mode.get(mode)
        per_joint = {}
        for joint in range(3):
            runs = [_run(mode, gains, joint, e0, scenario, tol, rules) for e0 in errors]
            per_joint[str(joint + 1)] = {'runs': runs,
                                         'converged_range': _range(errors, runs),
                                         'all_converged': all(r['converged'] for r in runs)}
        out['modes'][mode] = per_joint
    return out


def _range(errors, runs):
    """Widest interval of the grid around 0 over which every run converged."""
    ok = dict(zip(errors, (r['converged'] for r in runs)))
    if not ok[0.0]:
        return None
    lo = hi = 0.0
    for e in sorted(e for e in errors if e < 0)[::-1]:
        if not ok[e]:
            break
        lo = e
    for e in sorted(e for e in errors if e > 0):
        if not ok[e]:
            break
        hi = e
    return [lo, hi]
