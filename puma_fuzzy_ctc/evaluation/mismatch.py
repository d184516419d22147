"""
The mismatch study: the controllers against a plant that is not their own model.

Each mode, with its default and its tuned gains (docs/tuned_gains.yaml, Table 2), runs the
step and the ramp against the MuJoCo plant (the package's URDF, `MujocoEngine`) under:

- ``mujoco``: the plant as compiled, frictionless (the reference condition);
- ``friction``: the friction set of config/puma560_real_arm.yaml (Corke's);
- ``payload``: 2.5 kg at the wrist centre;
- ``links +30 %`` / ``links -30 %``: every link's mass and inertia scaled by 1.3 / 0.7
  (both signs, deterministic, so the two ends of the range are seen);
- ``all +30 %`` / ``all -30 %``: friction, payload and scaled links together.

The controllers keep their nominal model (Armstrong's constants). Reported per link: IAE,
final error, peak and RMS torque (`evaluation.metrics.tracking_metrics`). Nothing here is
random; the seed recorded in the settings is the sensor's (no noise is added).
"""

import numpy as np

from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics

__all__ = ['CONDITIONS', 'mismatch_study', 'mismatch_markdown']

PAYLOAD = 2.5
SCALE = 0.3
#: condition -> (friction?, payload kg, link scale)
CONDITIONS = {
    'mujoco': (False, 0.0, 1.0),
    'friction': (True, 0.0, 1.0),
    'payload': (False, PAYLOAD, 1.0),
    'links +30 %': (False, 0.0, 1.0 + SCALE),
    'links -30 %': (False, 0.0, 1.0 - SCALE),
    'all +30 %': (True, PAYLOAD, 1.0 + SCALE),
    'all -30 %': (True, PAYLOAD, 1.0 - SCALE),
}
#: (metric key, column head); no '|' in a head: it would split the Markdown column.
_METRICS = (('iae', 'IAE per link'), ('final', 'final error [rad]'),
            ('tau_peak', 'peak torque [N m]'), ('tau_rms', 'RMS torque [N m]'))


def _run(scn, mode, gains, engine, drive):
    from puma_fuzzy_ctc.simulation import simulate
    res = simulate(scn, mode, gains, engine=engine, drive=drive)
    m = tracking_metrics(res.t, res.q, res.q_ref, tau=res.tau)
    out = {key: np.asarray(m[key]).tolist() for key, _ in _METRICS}
    out['diverged'] = bool(res.diverged)
    out['events'] = {k: int(v) for k, v in res.events.items()}
    return out, res.settings


def mismatch_study(gain_sets, scenarios, real_arm=None, progress=None):
    """
    Run every mode and gain set on every scenario and condition.

    Parameters
    ----------
    gain_sets : dict
        ``{label: {mode: Gains}}``, e.g. ``{'default': ..., 'tuned': ...}``.
    scenarios : sequence of control.Scenario
        The references (step, ramp).
    real_arm : RealArm, optional
        Source of the friction set (default config/puma560_real_arm.yaml).
    progress : callable, optional
        Called with a line of text per condition.

    Returns
    -------
    dict
        ``settings`` (every setting, the engines' and drives') and ``rows`` (one per
        scenario, condition, gain set and mode, with the metrics per link).

    """
    from puma_fuzzy_ctc.simulation.mujoco_engine import MujocoEngine
    from puma_fuzzy_ctc.simulation.real_arm import load_real_arm
    arm = load_real_arm() if real_arm is None else real_arm
    rows, engines, run_settings = [], {}, None
    for cond, (friction, payload, scale) in CONDITIONS.items():
        if progress:
            progress(f'mismatch: {cond}')
        engine = MujocoEngine(payload=payload, link_scale=scale)
        drive = arm.drive(friction=friction, delay=False)
        engines[cond] = {'engine': engine.to_dict(), 'drive': drive.to_dict()}
        for scn in scenarios:
            for label, gains in gain_sets.items():
                for mode, g in gains.items():
                    metrics, run_settings = _run(scn, mode, g, engine, drive)
                    rows.append({'scenario': scn.name, 'condition': cond, 'gains': label,
                                 'mode': mode, **metrics})
    settings = {'conditions': {k: {'friction': v[0], 'payload': v[1], 'link_scale': v[2]}
                               for k, v in CONDITIONS.items()},
                'per_condition': engines, 'real_arm': arm.to_dict(),
                'scenarios': [s.to_dict() for s in scenarios],
                'gains': {lab: {m: g.to_dict() for m, g in gs.items()}
                          for lab, gs in gain_sets.items()},
                'controller_model': 'armstrong1986 (nominal)', 'seed': 0,
                'dt': run_settings['dt'], 'substeps': run_settings['substeps']}
    return {'settings': settings, 'rows': rows}


def mismatch_markdown(result):
    """Render the study: one row per scenario, condition, gains and mode; 3 links a cell."""
    from puma_fuzzy_ctc.evaluation.tables import markdown_table
    head = ['scenario', 'condition', 'gains', 'mode'] + [name for _, name in _METRICS]
    rows = []
    for r in result['rows']:
        cells = [' / '.join(f'{x:.3g}' for x in r[key]) for key, _ in _METRICS]
        mode = r['mode'] + (' (diverged)' if r['diverged'] else '')
        rows.append([r['scenario'], r['condition'], r['gains'], mode] + cells)
    return markdown_table(head, rows)
