"""
The fuzzy Lyapunov condition checked on the defuzzified map, not only at the rule peaks.

The synthesis (Margaliot and Langholz) works with the double integrator ``x1' = x2``,
``x2' = u`` and ``V = (x1^2 + x2^2) / 2``. The controller's outer loop is ``v = Ku F(x1,
x2)`` on ``x1 = Kp e``, ``x2 = Kd e'``, and the error obeys ``e'' = -v`` under exact
computed torque, so ``u = -F`` is the map's output in the sign that makes the error decay
and::

    V' = x1 x2 + x2 u = x2 (x1 - F(x1, x2)).

`control.lyapunov` checks the sign of ``V'`` at the 49 rule peaks only. `check_map`
evaluates it on a grid of the whole universe [-6, 6]^2 with the exact centroid (`FuzzyPD`):
the share of the grid where ``V' >= 0`` (the condition fails or is marginal), the share
where ``V' > 0``, and the largest connected region of ``V' > 0`` that reaches toward the
origin. `origin_wedges` gives the same near the origin in closed form from the map's
small-signal gradients (`control.slopes.octant_gradients`): in an octant where
``F ~ g1 x1 + g2 x2``, ``V' ~ x2 ((1 - g1) x1 - g2 x2)``, so a wedge of ``V' > 0``
reaches the origin wherever that quadratic form is positive somewhere in the octant.

``V' = 0`` on the whole axis ``x2 = 0`` for every table (``V'`` has the factor ``x2``),
so ``positive_share`` includes that grid row (1 / n of the grid).
"""

import numpy as np

from puma_fuzzy_ctc.control.fuzzy import UNIVERSE, FuzzyPD, rule_table
from puma_fuzzy_ctc.control.slopes import octant_gradients
from puma_fuzzy_ctc.errors import UserError

__all__ = ['vdot', 'check_map', 'origin_wedges', 'DEFAULT_GRID']

#: Points per axis of the default grid (spacing 0.02 on [-6, 6]).
DEFAULT_GRID = 601


def vdot(table, x1, x2):
    """``V' = x2 (x1 - F(x1, x2))`` of rule table ``table`` at scaled inputs ``x1, x2``."""
    f = FuzzyPD(rule_table(table)).evaluate(x1, x2)
    return np.asarray(x2) * (np.asarray(x1) - f)


def _grid(n):
    if not isinstance(n, (int, np.integer)) or isinstance(n, bool) or n < 3 or n % 2 == 0:
        raise UserError(f'the grid needs an odd number >= 3 of points per axis (so it holds '
                        f'the origin); got {n!r}')
    return np.linspace(-UNIVERSE, UNIVERSE, int(n))


def _components(mask):
    """Label the 8-connected components of a boolean grid; returns (labels, count)."""
    from scipy import ndimage
    return ndimage.label(mask, structure=np.ones((3, 3), dtype=int))


def _regions(x, positive):
    """Every 8-connected region of ``V' > 0``: share, distance from the origin, extent."""
    labels, count = _components(positive)
    x1, x2 = np.meshgrid(x, x, indexing='ij')
    r = np.hypot(x1, x2)
    out = []
    for k in range(1, count + 1):
        region = labels == k
        out.append({'share': float(region.mean()), 'distance_to_origin': float(r[region].min()),
                    'max_radius': float(r[region].max()),
                    'x1_range': [float(x1[region].min()), float(x1[region].max())],
                    'x2_range': [float(x2[region].min()), float(x2[region].max())]})
    return sorted(out, key=lambda e: (e['distance_to_origin'], -e['share']))


def origin_wedges(table):
    """
    Octants where a wedge of ``V' > 0`` reaches the origin, from the small-signal map.

    Returns
    -------
    list of dict
        One entry per octant with a wedge: ``quadrant`` (signs of x1, x2), ``larger``
        (which input is larger in magnitude there), the gradients ``(g1, g2)`` and the
        wedge's edge ``ratio``: ``V' > 0`` where ``x1 / x2`` lies beyond it (for
        ``F = 1.5 (x1 + x2)`` that is ``|x1| > 3 |x2|`` with opposite signs).

    """
    out = []
    for (s1, s2, larger), (g1, g2) in octant_gradients(table).items():
        # V'/x2^2 = (1 - g1) t - g2 with t = x1 / x2; the octant holds t of sign s1 s2
        # with |t| >= 1 (x1 larger) or |t| <= 1 (x2 larger)
        ts = np.linspace(1.0, 1e3, 4001) if larger == 'x1' else np.linspace(1e-6, 1.0, 4001)
        t = s1 * s2 * ts
        if np.any((1.0 - g1) * t - g2 > 1e-12):
            edge = g2 / (1.0 - g1) if g1 != 1.0 else None
            out.append({'quadrant': [s1, s2], 'larger': larger, 'gradient': [g1, g2],
                        'ratio': None if edge is None else float(edge)})
    return out


def check_map(table, n=DEFAULT_GRID, name='custom'):
    """
    Check ``V' < 0`` of a rule table's defuzzified map on an ``n x n`` grid of [-6, 6]^2.

    Parameters
    ----------
    table : array_like, shape (7, 7)
        Rule table (set indices or labels).
    n : int
        Odd number of grid points per axis (the grid holds the origin).
    name : str
        How the result names the table.

    Returns
    -------
    dict
        ``table`` (name), ``grid`` (what was evaluated), ``positive_share`` (share of the
        grid points with ``V' >= 0``), ``strict_positive_share`` (``V' > 0``),
        ``zero_axis_share`` (the row ``x2 = 0``, where ``V' = 0`` identically),
        ``regions`` (every 8-connected region of ``V' > 0``, nearest to the origin first:
        share, distance to the origin, extent), ``origin_region`` (the nearest of them, or
        None), ``largest_region``, ``origin_wedges`` (`origin_wedges`) and ``max_vdot``.

    """
    table = rule_table(table)
    x = _grid(n)
    x1, x2 = np.meshgrid(x, x, indexing='ij')
    v = vdot(table, x1.ravel(), x2.ravel()).reshape(x1.shape)
    positive = v > 0.0
    regions = _regions(x, positive)
    return {'table': name,
            'grid': {'points_per_axis': int(n), 'range': [-UNIVERSE, UNIVERSE],
                     'spacing': float(x[1] - x[0]),
                     'system': "x1' = x2, x2' = u = -F(x1, x2), V = (x1^2 + x2^2)/2, "
                               "V' = x2 (x1 - F)",
                     'inference': 'exact min-max-centroid (control.fuzzy)'},
            'positive_share': float(np.mean(v >= 0.0)),
            'strict_positive_share': float(np.mean(positive)),
            'zero_axis_share': 1.0 / int(n),
            'max_vdot': float(v.max()),
            'origin_region': regions[0] if regions else None,
            'largest_region': max(regions, key=lambda e: e['share']) if regions else None,
            'regions': regions,
            'origin_wedges': origin_wedges(table)}
