"""
The Lyapunov condition over the defuzzified map (control/lyapunov_map.py).

Oracles: a numerical centroid written here (trapezoid rule over the output universe, not
the package's closed form) for the sign of V' on a coarse grid, and the hand derivation
of the small-signal wedge: near the origin F = 1.5 (x1 + x2) in the opposite-sign quadrants
(docs/fuzzy.md, control/slopes.py), so V' = x2 (x1 - F) = -x2 (0.5 x1 + 1.5 x2), which is
positive exactly where x1 x2 < 0 and |x1| > 3 |x2|.
"""

import numpy as np
import pytest

from puma_fuzzy_ctc.control.fuzzy import lyapunov_table, standard_table
from puma_fuzzy_ctc.control.lyapunov_map import check_map, origin_wedges, vdot
from puma_fuzzy_ctc.errors import UserError

TABLES = {'standard': standard_table(), 'lyapunov': lyapunov_table()}
# 12001 output points, h = 1e-3: by the bound derived in test_fuzzy.py (14.6 h^2) the
# numerical centroid is within 1.5e-5 of the exact one, so |V' error| <= 6 * 1.5e-5 = 9e-5.
Y = np.linspace(-6.0, 6.0, 12001)
H = Y[1] - Y[0]
ORACLE_VDOT_ERR = 1e-4


def _tri(x, peak):
    return np.maximum(0.0, 1.0 - np.abs(x - peak) / 2.0)


MU = np.stack([_tri(Y, -6.0 + 2.0 * k) for k in range(7)])


def _centroid(x1, x2, table):
    w = np.zeros(7)
    for i in range(7):
        for j in range(7):
            k = table[i, j]
            w[k] = max(w[k], min(_tri(x1, -6.0 + 2 * i), _tri(x2, -6.0 + 2 * j)))
    agg = np.max(np.minimum(w[:, None], MU), axis=0)

    def trapz(f):
        return H * (f.sum() - 0.5 * (f[0] + f[-1]))

    return trapz(Y * agg) / trapz(agg)


@pytest.mark.parametrize('name', TABLES)
def test_positive_share_matches_a_numerical_centroid(name):
    n = 41
    x = np.linspace(-6.0, 6.0, n)
    v = np.array([[b * (a - _centroid(a, b, TABLES[name])) for b in x] for a in x])
    share = check_map(TABLES[name], n=n)['positive_share']
    # points whose oracle V' lies within its error of 0 may fall either way (x2 = 0 row:
    # V' = 0 exactly in both, so it counts as >= 0 in both)
    sure_pos = np.sum(v >= ORACLE_VDOT_ERR) + n
    unsure = np.sum(np.abs(v) < ORACLE_VDOT_ERR) - n
    assert sure_pos / n ** 2 <= share <= (sure_pos + unsure) / n ** 2


@pytest.mark.parametrize('name', TABLES)
def test_wedge_at_the_origin_is_the_hand_derived_one(name):
    wedges = origin_wedges(TABLES[name])
    assert sorted(tuple(w['quadrant']) for w in wedges) == [(-1, 1), (1, -1)]
    for w in wedges:
        assert w['larger'] == 'x1'
        assert w['ratio'] == pytest.approx(-3.0, rel=1e-9)
    # inside the wedge (|x1| > 3 |x2|, opposite signs) V' > 0, outside it V' < 0; the point
    # (0.3, -0.05) is the example
    t = TABLES[name]
    assert vdot(t, 0.3, -0.05) > 0 and vdot(t, -0.3, 0.05) > 0
    assert vdot(t, 0.01, -0.002) > 0
    assert vdot(t, 0.01, -0.004) < 0 and vdot(t, 0.3, 0.05) < 0


def test_the_x2_axis_is_marginal_and_counted():
    out = check_map(standard_table(), n=21)
    x = np.linspace(-6.0, 6.0, 21)
    assert np.all(vdot(standard_table(), x, 0.0 * x) == 0.0)
    assert out['zero_axis_share'] == pytest.approx(1 / 21)
    assert out['positive_share'] >= out['strict_positive_share'] + 1 / 21 - 1e-12


def test_regions_are_reported_nearest_first_and_cover_the_strict_share():
    out = check_map(lyapunov_table(), n=101)
    regions = out['regions']
    assert regions and out['origin_region'] == regions[0]
    dist = [r['distance_to_origin'] for r in regions]
    assert dist == sorted(dist)
    assert sum(r['share'] for r in regions) == pytest.approx(out['strict_positive_share'])
    assert out['largest_region']['share'] == max(r['share'] for r in regions)


@pytest.mark.parametrize('n', [2, 600, 1, 'x', True])
def test_bad_grid_is_a_user_error(n):
    with pytest.raises(UserError, match='odd number'):
        check_map(standard_table(), n=n)
