"""
The fuzzy gain-scheduled PD law (mode ``fgs``, control/laws.py).

Oracles: the pd kernel run with the scheduled gains computed here from `FuzzyPD` on the
two schedule tables (a second route to the same law), the hand-derived edge value of the
schedule (the PB half set's centroid 16/3, so a factor 2^(8/9)), and the first-order
equality with pd (both schedule tables map the origin to Z, so the factors are 1 + O(|e|)).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from puma_fuzzy_ctc.control import default_gains, mode_code
from puma_fuzzy_ctc.control.fuzzy import FuzzyPD
from puma_fuzzy_ctc.control.laws import (FGS_KD_TABLE, FGS_KP_TABLE,
                                         ComputedTorqueController)

Q = np.array([0.2, -1.4, 1.3])
ZERO = np.zeros(3)


def _scheduled(gains, e, f):
    kp, kd, ku = (np.asarray(g) for g in gains.as_arrays())
    x1, x2 = ku * e, ku * (kd / kp) * f
    sp = 2.0 ** (FuzzyPD(FGS_KP_TABLE).evaluate(x1, x2) / 6.0)
    sd = 2.0 ** (FuzzyPD(FGS_KD_TABLE).evaluate(x1, x2) / 6.0)
    return {'kp': kp * sp, 'kd': kd * sd}


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_fgs_is_pd_with_the_scheduled_gains(seed):
    rng = np.random.default_rng(seed)
    gains = default_gains('fgs')
    e, f = rng.uniform(-1.5, 1.5, 3), rng.uniform(-2.0, 2.0, 3)
    qd = rng.uniform(-0.5, 0.5, 3)
    ref = (Q + e, qd + f, rng.uniform(-1, 1, 3))
    fgs = ComputedTorqueController('fgs', gains=gains, torque_limits=[1e6] * 3)
    pd = ComputedTorqueController('pd', gains=_scheduled(gains, e, f), torque_limits=[1e6] * 3)
    # the same kernel arithmetic but for the order of two products: rounding only
    assert_allclose(fgs.compute(Q, qd, *ref), pd.compute(Q, qd, *ref), rtol=1e-12, atol=1e-9)


def test_schedule_edges_and_first_order_equality_with_pd():
    # at x1 = 6 (the universe's edge) only the PB row fires: F = 16/3, Kp x 2^(8/9)
    assert FuzzyPD(FGS_KP_TABLE).evaluate(6.0, 0.0) == pytest.approx(16 / 3)
    assert FuzzyPD(FGS_KD_TABLE).evaluate(6.0, 0.0) == pytest.approx(-16 / 3)
    assert FuzzyPD(FGS_KD_TABLE).evaluate(0.0, 6.0) == pytest.approx(16 / 3)
    fgs = ComputedTorqueController('fgs', model_free=True, torque_limits=[1e6] * 3)
    pd = ComputedTorqueController('pd', model_free=True, torque_limits=[1e6] * 3)
    for e in (1e-3, 1e-5):
        ratio = np.array(fgs.compute(Q, ZERO, Q + e, ZERO, ZERO)) / \
            np.array(pd.compute(Q, ZERO, Q + e, ZERO, ZERO))
        # the factor is 2^(c Ku e / 6) with c <= 2 (F's largest slope): 1 + O(e)
        assert np.all(np.abs(ratio - 1.0) <= 2.0 * 4.0 * e * np.log(2) / 6 * 1.01)
        assert np.all(ratio > 1.0)   # a nonzero error raises Kp


def test_fgs_is_a_mode_of_the_core_but_not_a_default_one():
    from puma_fuzzy_ctc.control.modes import LAWS, MODES
    assert mode_code('fgs') == 3 and 'fgs' in LAWS and 'fgs' not in MODES
    g = default_gains('fgs')
    assert g.kp == default_gains('pd').kp and g.kd == default_gains('pd').kd
    from puma_fuzzy_ctc.tuning.search import default_bounds
    assert set(default_bounds('fgs')) == {'kp', 'kd', 'ku'}


def test_fgs_simulates_and_compares():
    from puma_fuzzy_ctc.evaluation.comparison import ComparisonConfig, run_comparison
    cfg = ComparisonConfig(modes=('pd', 'fgs'), scenarios=('step',), duration=0.5)
    res = run_comparison(cfg)
    assert set(res.gains) == {'pd', 'fgs'}
    assert np.all(np.isfinite(res.metrics['step', 'nominal', 'fgs']['iae']))
    # the comparison's per-case runs keep the drive's event counts (issue 23)
    assert set(res.runs['step', 'nominal', 'fgs'].events) >= {'clamped'}
