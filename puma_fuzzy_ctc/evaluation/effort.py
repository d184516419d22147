"""
The comparison at equal control effort: each mode's outer loop scaled to a common RMS torque.

Equal gains do not mean equal effort: a controller that spends more torque can track
better. Here each mode's whole outer loop is scaled by one factor ``c`` (pd: Kp and Kd
times c; fuzzy modes: Ku times c, which scales their linearised Kp and Kd alike) until its
effort, the RMS torque ``sqrt(sum_j tau_rms_j^2)`` over the run (N m), equals a target
(by default the pd mode's at its own gains). ``c`` is found on a log grid and refined by
interpolation (where the effort curve crosses the target more than once, the crossing
nearest to c = 1), then the run at ``c`` is measured.

The RMS torque counts the feed-forward ``A_hat(q) q_d'' + N_hat(q, q')`` that every mode
spends alike (on the ramp most of pd's torque); `feedback_effort` is the same figure of the
feedback part alone, ``tau - tau_ff`` with ``tau_ff`` the law's torque at zero outer loop on
the run's own states, reported beside it.
"""

import numpy as np

from puma_fuzzy_ctc.control import Gains, default_gains
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.simulation.simulate import simulate

__all__ = ['effort', 'feedback_effort', 'scaled_gains', 'equal_effort']


def effort(res):
    """Return the RMS torque of runs, ``sqrt(sum over links of tau_rms^2)``, N m; shape = batch."""
    met = tracking_metrics(res.t, res.q, res.q_ref, res.tau)
    return np.sqrt(np.sum(met['tau_rms'] ** 2, axis=-1))


def feedback_effort(res, model=None):
    """
    Return the RMS torque of the feedback part alone, as `effort`, N m; shape = batch.

    The feed-forward is the computed torque with a zero outer loop (the pd law with zero
    gains, no saturation) on the run's own states and reference with the nominal ``model``
    (default Armstrong 1986, the studies' controller model); the feedback part is the
    applied torque minus it (its saturation included).
    """
    from puma_fuzzy_ctc.control.laws import _ctc_batch
    from puma_fuzzy_ctc.model.params import as_param_array
    flat = [np.ascontiguousarray(np.broadcast_to(a, res.q.shape)).reshape(-1, 3)
            for a in (res.q, res.qd, res.q_ref, res.qd_ref, res.qdd_ref)]
    n = flat[0].shape[0]
    tau_ff = np.empty((n, 3))
    # the pd kernel with zero gains is the feed-forward alone (gains > 0 are required of a
    # controller, so the kernel is called directly); limits 1e300: no saturation
    _ctc_batch(0, *flat, np.zeros((n, 3, 3)), np.zeros((7, 7), dtype=np.int64),
               as_param_array(model), np.full(3, 1e300),
               not res.settings.get('model_free', False), tau_ff)
    fb = res.tau - tau_ff.reshape(res.q.shape)
    met = tracking_metrics(res.t, res.q, res.q_ref, fb)
    return np.sqrt(np.sum(met['tau_rms'] ** 2, axis=-1))


def scaled_gains(mode, gains, c):
    """Return gains with the outer loop scaled by ``c``: a mapping of (..., 3) arrays."""
    c = np.asarray(c, dtype=float)[..., None]
    kp, kd, ku = (np.asarray(g, dtype=float) for g in gains.as_arrays())
    if mode in ('pd', 'fgs'):   # fgs: its PD gains (the schedule's inputs keep Kd / Kp)
        return {'kp': kp * c, 'kd': kd * c, 'ku': np.broadcast_to(ku, c.shape[:-1] + (3,))}
    return {'kp': np.broadcast_to(kp, c.shape[:-1] + (3,)),
            'kd': np.broadcast_to(kd, c.shape[:-1] + (3,)), 'ku': ku * c}


def _crossing(grid, curve, target):
    """Scale where the effort curve crosses ``target``, nearest to 1 in log scale, or None."""
    d = curve - target
    found = []
    for k in range(len(grid) - 1):
        if d[k] == 0.0:
            found.append(float(grid[k]))
        elif d[k] * d[k + 1] < 0.0:
            w = d[k] / (d[k] - d[k + 1])
            found.append(float(np.exp((1 - w) * np.log(grid[k]) + w * np.log(grid[k + 1]))))
    if d[-1] == 0.0:
        found.append(float(grid[-1]))
    return min(found, key=lambda c: abs(np.log(c))) if found else None


def equal_effort(scenario, modes, gains=None, target=None, grid=np.logspace(-1, 1, 41),
                 rules=None):
    """
    Scale every mode to the same RMS torque on ``scenario`` and measure its errors.

    Parameters
    ----------
    scenario : control.Scenario
        The reference.
    modes : sequence of str
        Modes to compare.
    gains : dict, optional
        ``{mode: Gains}``; default each mode's defaults.
    target : float, optional
        Effort to match, N m; default the first mode's effort at its own gains.
    grid : array_like
        Scale factors tried (increasing).
    rules : optional
        Rule table of the fuzzy modes (`ComputedTorqueController`).

    Returns
    -------
    dict
        ``target`` and, per mode, ``c`` (the scale), ``effort`` (measured at ``c``),
        ``metrics`` (per-link arrays at ``c``), ``own`` (effort at c = 1), ``feedback``
        and ``own_feedback`` (`feedback_effort` at ``c`` and at c = 1) and
        ``reachable`` (the efforts the grid spans); ``c``, ``effort`` and ``metrics`` are
        None where saturation keeps the target out of reach.

    """
    gains = {m: (gains or {}).get(m) or default_gains(m) for m in modes}
    grid = np.asarray(grid, dtype=float)
    out = {'modes': {}}
    for mode in modes:
        g = gains[mode] if isinstance(gains[mode], Gains) else Gains.from_dict(gains[mode])
        curve = effort(simulate(scenario, mode, gains=scaled_gains(mode, g, grid),
                                rules=rules))
        own_run = simulate(scenario, mode, gains=g, rules=rules)
        own = float(effort(own_run))
        own_fb = float(feedback_effort(own_run))
        if target is None:
            target = own
        c = _crossing(grid, curve, target)
        if c is None:
            # saturation caps the effort: no scale reaches the target
            out['modes'][mode] = {'c': None, 'effort': None, 'own': own,
                                  'own_feedback': own_fb, 'feedback': None,
                                  'reachable': [float(curve.min()), float(curve.max())],
                                  'metrics': None}
            continue
        res = simulate(scenario, mode, gains=scaled_gains(mode, g, c), rules=rules)
        met = tracking_metrics(res.t, res.q, res.q_ref, res.tau)
        out['modes'][mode] = {'c': c, 'effort': float(effort(res)), 'own': own,
                              'own_feedback': own_fb, 'feedback': float(feedback_effort(res)),
                              'reachable': [float(curve.min()), float(curve.max())],
                              'metrics': {k: np.asarray(v).tolist() for k, v in met.items()}}
    out['target'] = float(target)
    return out
