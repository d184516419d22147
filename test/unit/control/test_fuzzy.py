"""
Tests of the exact min-max-centroid fuzzy map and its two rule tables.

Three independent references check ``FuzzyPD``: scikit-fuzzy's Mamdani ``control`` API, a
dense trapezoid-rule centroid written here, and the tables as printed in the spec
(shared/spec/control.md, "Fuzzy map F" and "Lyapunov synthesis table").
"""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest
import skfuzzy
from skfuzzy import control as ctrl

from puma_fuzzy_ctc.control.fuzzy import (format_table, FuzzyPD, lyapunov_rule_report,
                                          lyapunov_table, PEAKS, rule_table, SET_NAMES,
                                          standard_table)

# skfuzzy 0.5.0 calls np.maximum with three positional arguments, deprecated in numpy 2.
pytestmark = pytest.mark.filterwarnings(
    'ignore:Passing more than 2 positional arguments:DeprecationWarning')

TABLES = ('standard', 'lyapunov')
U_MAX = 16.0 / 3.0  # centroid of the fully fired PB half triangle: (16/3) / 1

# The tables exactly as printed in shared/spec/control.md (rows x1, columns x2). Typed by
# hand from the spec, not generated, so they are an independent source for the code's tables.
SPEC_STANDARD = [
    'NB NB NB NB NM NS Z',
    'NB NB NB NM NS Z  PS',
    'NB NB NM NS Z  PS PM',
    'NB NM NS Z  PS PM PB',
    'NM NS Z  PS PM PB PB',
    'NS Z  PS PM PB PB PB',
    'Z  PS PM PB PB PB PB',
]
# Our synthesis of the spec's condition (checked rule by rule below; printed in docs/fuzzy.md).
OUR_LYAPUNOV = [
    'NB NB NB NS Z  Z  Z',
    'NB NB NB NS Z  Z  Z',
    'NM NM NM NS Z  Z  Z',
    'NS NS NS Z  PS PS PS',
    'Z  Z  Z  PS PM PM PM',
    'Z  Z  Z  PS PB PB PB',
    'Z  Z  Z  PS PB PB PB',
]


def _names(rows):
    return np.array([r.split() for r in rows])


def _idx(rows):
    lookup = {n: k for k, n in enumerate(SET_NAMES)}
    return np.array([[lookup[n] for n in r.split()] for r in rows])


# Points on the edges and corners of the universe: the bounds, points just inside them, the
# peaks, the crossings of neighbouring sets (odd integers) and a few generic values.
EDGE_VALUES = np.array([-6.0, -6.0 + 1e-9, -5.999, -5.0, -4.0, -3.3, -2.0, -1e-9, 0.0, 1e-9,
                        0.7, 2.0, 3.0, 4.0, 5.5, 5.999, 6.0 - 1e-9, 6.0])


def _edge_points():
    g1, g2 = np.meshgrid(EDGE_VALUES, EDGE_VALUES, indexing='ij')
    return g1.ravel(), g2.ravel()


def _random_points(n=400, seed=20240):
    rng = np.random.default_rng(seed)
    x = rng.uniform(-6.0, 6.0, size=(2, n))
    return x[0], x[1]


# ---------------------------------------------------------------------------------------------
# 1. scikit-fuzzy oracle
# ---------------------------------------------------------------------------------------------

def _skfuzzy_system(table):
    # linspace, not arange: skfuzzy needs the endpoint +-6 exactly in the universe; step 0.01
    # puts every peak and crossing of the sets on a sample.
    universe = np.linspace(-6.0, 6.0, 1201)
    x1 = ctrl.Antecedent(universe, 'x1')
    x2 = ctrl.Antecedent(universe, 'x2')
    u = ctrl.Consequent(universe, 'u', defuzzify_method='centroid')
    for var in (x1, x2, u):
        for k, name in enumerate(SET_NAMES):
            peak = -6.0 + 2.0 * k
            # NB = trimf [-8, -6, -4] cut to the universe, PB likewise.
            var[name] = skfuzzy.trimf(universe, [peak - 2.0, peak, peak + 2.0])
    rules = [ctrl.Rule(x1[SET_NAMES[i]] & x2[SET_NAMES[j]], u[SET_NAMES[table[i][j]]])
             for i in range(7) for j in range(7)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def _skfuzzy_eval(sim, x1, x2):
    # skfuzzy's array mode evaluates the same Mamdani pipeline on all points at once; its
    # scalar mode costs ~20-60 ms a point (test_skfuzzy_array_mode_equals_scalar_mode checks
    # the two agree).
    sim.input['x1'] = np.asarray(x1, dtype=float)
    sim.input['x2'] = np.asarray(x2, dtype=float)
    sim.compute()
    return np.asarray(sim.output['u'], dtype=float)


@pytest.fixture(scope='module')
def oracle_tables():
    # Built from the literal tables above, not from the code, so a wrong table in the code
    # shows up as a mismatch here and in the table tests (never as a broken oracle).
    return {'standard': _idx(SPEC_STANDARD), 'lyapunov': _idx(OUR_LYAPUNOV)}


@pytest.fixture(scope='module')
def skfuzzy_reference(oracle_tables):
    """Compute scikit-fuzzy's outputs at the random and edge points, once per module."""
    ref = {}
    r1, r2 = _random_points()
    e1, e2 = _edge_points()
    for name, table in oracle_tables.items():
        # One array evaluation per table: each skfuzzy run has a fixed cost of seconds.
        out = _skfuzzy_eval(_skfuzzy_system(table), np.concatenate([r1, e1]),
                            np.concatenate([r2, e2]))
        ref[name, 'random'] = ((r1, r2), out[:r1.size])
        ref[name, 'edges'] = ((e1, e2), out[r1.size:])
    return ref


def test_skfuzzy_array_mode_equals_scalar_mode(oracle_tables):
    x1, x2 = _random_points(n=4, seed=7)
    batch = _skfuzzy_eval(_skfuzzy_system(oracle_tables['lyapunov']), x1, x2)
    # A fresh simulation, so no state of the array run carries over into the scalar runs.
    sim = _skfuzzy_system(oracle_tables['lyapunov'])
    scalar = []
    for a, b in zip(x1, x2):
        sim.input['x1'] = a
        sim.input['x2'] = b
        sim.compute()
        scalar.append(sim.output['u'])
    # Same code path on the same samples: equal up to rounding (observed bit-identical).
    assert_allclose(batch, scalar, rtol=0, atol=1e-12)


@pytest.mark.parametrize('kind', ['random', 'edges'])
@pytest.mark.parametrize('name', TABLES)
def test_matches_skfuzzy(skfuzzy_reference, name, kind):
    (x1, x2), expected = skfuzzy_reference[name, kind]
    got = FuzzyPD(name).evaluate(x1, x2)
    # skfuzzy samples the clipped output sets at step h = 0.01 and integrates the
    # piecewise-linear interpolant, so it errs by O(h^2) in the few cells holding a kink of
    # the aggregate (derivation as for the dense centroid below, with a larger h). Observed:
    # 1.4e-5 at most, in line with the spec's "about 1e-5"; 1e-4 is 7x that, while the
    # smallest change of a consequent or a formula moves F by far more.
    assert_allclose(got, expected, rtol=0, atol=1e-4)


# ---------------------------------------------------------------------------------------------
# 2. Dense numerical centroid (independent, trapezoid rule on a fine grid)
# ---------------------------------------------------------------------------------------------

# 480001 points: h = 2.5e-5, so every peak, foot and crossing of the sets (all integers) is a
# grid node and only clip and switch kinks fall inside cells.
DENSE_N = 480001
DENSE_Y = np.linspace(-6.0, 6.0, DENSE_N)
DENSE_H = 12.0 / (DENSE_N - 1)
# Error of the dense centroid (derivation): the aggregate g is piecewise linear with slopes in
# {0, +-1/2}. At most 4 output sets fire, giving <= 8 clip kinks (slope jump 1/2) and <= 3
# switch kinks between adjacent sets (jump <= 1): total jump <= 7. The trapezoid rule is exact
# on linear pieces and errs by <= h^2 |jump| / 8 per kink, so |dA| <= 7 h^2 / 8. For y g(y),
# pieces are quadratic with |(y g)''| <= 1 (<= h^2 over [-6, 6]) and its kink jumps are |y| <= 6
# times those of g: |dM| <= h^2 + 6 * 7 h^2 / 8. The area is >= 0.75 (some rule fires >= 1/2,
# and a half set clipped at 1/2 has area 0.75) and |centroid| <= 16/3, so
# |d centroid| <= (|dM| + 16/3 |dA|) / 0.75 ~= 14.6 h^2 = 9.1e-9 (rounding adds ~1e-13).
DENSE_ATOL = 1e-8


def _tri(x, peak):
    return np.maximum(0.0, 1.0 - np.abs(x - peak) / 2.0)


DENSE_MU = np.stack([_tri(DENSE_Y, -6.0 + 2.0 * k) for k in range(7)])


def _dense_centroid(x1, x2, table):
    x1 = min(max(x1, -6.0), 6.0)
    x2 = min(max(x2, -6.0), 6.0)
    mu1 = [_tri(x1, -6.0 + 2.0 * i) for i in range(7)]
    mu2 = [_tri(x2, -6.0 + 2.0 * j) for j in range(7)]
    w = np.zeros(7)
    for i in range(7):
        for j in range(7):
            k = table[i][j]
            w[k] = max(w[k], min(mu1[i], mu2[j]))
    fired = np.flatnonzero(w > 0.0)
    agg = np.max(np.minimum(w[fired, None], DENSE_MU[fired]), axis=0)

    def trapz(f):
        return DENSE_H * (np.sum(f) - 0.5 * (f[0] + f[-1]))

    return trapz(DENSE_Y * agg) / trapz(agg)


@pytest.mark.parametrize('name', TABLES)
def test_matches_dense_centroid(name):
    table = _idx(SPEC_STANDARD if name == 'standard' else OUR_LYAPUNOV)
    x1, x2 = _random_points(n=150, seed=99)
    e1, e2 = _edge_points()
    x1 = np.concatenate([x1, e1[::3]])
    x2 = np.concatenate([x2, e2[::3]])
    expected = [_dense_centroid(a, b, table) for a, b in zip(x1, x2)]
    # DENSE_ATOL is the bound derived above; 1.3e-10 at most observed.
    assert_allclose(FuzzyPD(name).evaluate(x1, x2), expected, rtol=0, atol=DENSE_ATOL)


# ---------------------------------------------------------------------------------------------
# 3. Properties
# ---------------------------------------------------------------------------------------------

def _grid(n=121, lim=6.0):
    g = np.linspace(-lim, lim, n)
    return np.meshgrid(g, g, indexing='ij')


@pytest.mark.parametrize('name', TABLES)
def test_odd_symmetry(name):
    f = FuzzyPD(name)
    r1, r2 = _random_points(n=500, seed=3)
    g1, g2 = _grid()
    for x1, x2 in ((r1, r2), (g1, g2)):
        # Mirrored points fall in mirrored cells with the same weights, so the closed form
        # differs only by rounding of a sum of a few O(10) terms: 1e-12 is far above it.
        assert_allclose(f(-x1, -x2), -f(x1, x2), rtol=0, atol=1e-12)


@pytest.mark.parametrize('name', TABLES)
def test_output_range_and_corner_extremes(name):
    f = FuzzyPD(name)
    g1, g2 = _grid(241)
    out = f(g1, g2)
    # Rounding allowance only: 16/3 is the centroid of the fully fired PB set, the largest any
    # aggregate over [-6, 6] can have.
    assert np.all(np.abs(out) <= U_MAX + 1e-12)
    assert_allclose(out.max(), U_MAX, rtol=0, atol=1e-12)
    assert_allclose(out.min(), -U_MAX, rtol=0, atol=1e-12)
    assert_allclose(f(6.0, 6.0), U_MAX, rtol=0, atol=1e-12)
    assert_allclose(f(-6.0, -6.0), -U_MAX, rtol=0, atol=1e-12)
    # Opposite corners fire one rule whose consequent is Z in both tables.
    assert_allclose(f(6.0, -6.0), 0.0, rtol=0, atol=1e-12)
    assert_allclose(f(-6.0, 6.0), 0.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize('name', TABLES)
def test_saturation(name):
    f = FuzzyPD(name)
    inside = np.array([-6.0, -3.1, 0.0, 2.5, 6.0])
    far = np.array([-1e6, -6.0 - 1e-12, -6.5, 6.5, 6.0 + 1e-12, 40.0, 1e300])
    a, b = np.meshgrid(far, inside, indexing='ij')
    clip = np.clip(a, -6.0, 6.0)
    # Inputs are saturated before any arithmetic, so the values are identical, not just close.
    assert_array_equal(f(a, b), f(clip, b))
    assert_array_equal(f(b, a), f(b, clip))
    assert_array_equal(f(a, a), f(clip, clip))


@pytest.mark.parametrize('name', TABLES)
def test_origin_is_zero(name):
    assert FuzzyPD(name)(0.0, 0.0) == 0.0


def test_standard_peak_x1_2_gives_exactly_2():
    # Only PS x Z -> PS fires, fully: the output is the centroid of PS, its peak.
    assert FuzzyPD('standard')(2.0, 0.0) == 2.0


@pytest.mark.parametrize('j', range(7))
@pytest.mark.parametrize('i', range(7))
@pytest.mark.parametrize('name', TABLES)
def test_single_rule_at_peaks(name, i, j):
    # At the peaks (c_i, c_j) exactly one rule fires, fully; the output is its consequent's
    # centroid: the peak for interior sets, +-16/3 for the half sets PB/NB.
    f = FuzzyPD(name)
    k = f.table[i, j]
    expected = {0: -U_MAX, 6: U_MAX}.get(k, PEAKS[k])
    # One set, no overlap: the closed form is exact up to one division (1e-12 is ample).
    assert_allclose(f(PEAKS[i], PEAKS[j]), expected, rtol=0, atol=1e-12)


def test_batch_shapes_and_scalar_equivalence():
    f = FuzzyPD('lyapunov')
    out = f(1.3, -2.2)
    assert type(out) is float
    assert type(f(np.float64(1.3), 2)) is float

    rng = np.random.default_rng(11)
    x1 = rng.uniform(-7, 7, size=(4, 5))
    x2 = rng.uniform(-7, 7, size=5)
    out = f.evaluate(x1, x2)
    assert out.shape == (4, 5)
    expected = np.array([[f(x1[a, b], x2[b]) for b in range(5)] for a in range(4)])
    # The batch loop calls the same scalar kernel: identical results.
    assert_array_equal(out, expected)

    flat = f(x1[0], x2)
    assert flat.shape == (5,)
    assert_array_equal(flat, expected[0])
    assert f(x1[:, :1], 0.5).shape == (4, 1)
    assert f(np.zeros((0,)), 1.0).shape == (0,)
    # Non-contiguous views are handled.
    assert_array_equal(f(x1.T, x2[:4]), f(np.ascontiguousarray(x1.T), x2[:4]))


# ---------------------------------------------------------------------------------------------
# 4. Tables
# ---------------------------------------------------------------------------------------------

def test_standard_table_matches_spec():
    assert_array_equal(standard_table(), _idx(SPEC_STANDARD))
    i = np.arange(-3, 4)
    assert_array_equal(standard_table(), np.clip(i[:, None] + i[None, :], -3, 3) + 3)
    assert_array_equal(FuzzyPD('standard').table, _idx(SPEC_STANDARD))


def test_tables_from_names_and_indices():
    names = _names(SPEC_STANDARD)
    assert_array_equal(rule_table(names), standard_table())
    assert_array_equal(rule_table(names.tolist()), standard_table())
    assert_array_equal(rule_table(standard_table().astype(float)), standard_table())
    custom = FuzzyPD(names)
    assert custom.name == 'custom'
    x1, x2 = _random_points(n=50, seed=5)
    assert_array_equal(custom(x1, x2), FuzzyPD('standard')(x1, x2))


def test_format_table_renders_rows_and_columns():
    text = format_table(standard_table())
    lines = text.splitlines()
    assert lines[0] == '| x1 \\ x2 | NB | NM | NS | Z | PS | PM | PB |'
    assert lines[2] == '| NB | NB | NB | NB | NB | NM | NS | Z |'
    assert lines[8] == '| PB | Z | PS | PM | PB | PB | PB | PB |'
    assert len(lines) == 9


def test_lyapunov_acts_less_than_standard():
    # Rule by rule the Lyapunov consequent is Z or has the standard one's sign with no larger
    # magnitude (docs/fuzzy.md); on a grid the map inherits it (observed to 4e-16: rounding).
    s = standard_table() - 3
    lyap = lyapunov_table() - 3
    assert np.all(np.abs(lyap) <= np.abs(s))
    assert np.all((lyap == 0) | (np.sign(lyap) == np.sign(s)))
    g1, g2 = _grid(241)
    fs, fl = FuzzyPD('standard')(g1, g2), FuzzyPD('lyapunov')(g1, g2)
    assert np.all(np.abs(fl) <= np.abs(fs) + 1e-12)
    assert np.all(fl * fs >= -1e-12)


def _violates(i, j, k):
    """
    Tell whether rule (x1 set i, x2 set j) -> u set k breaks the Lyapunov condition.

    Indices 0..6; peaks are 2 (index - 3), so signs can be taken on index differences.
    ``c2 != 0``: needs c2 (c1 - u) < 0; ``c2 == 0``: u must have the sign of c1.
    """
    s2 = np.sign(j - 3)
    if s2 != 0:
        return not s2 * (i - k) < 0
    return np.sign(k - 3) != np.sign(i - 3)


def test_lyapunov_table_literal():
    assert_array_equal(lyapunov_table(), _idx(OUR_LYAPUNOV))
    assert_array_equal(FuzzyPD('lyapunov').table, _idx(OUR_LYAPUNOV))


def test_tables_agree_on_central_rules():
    # The nine rules NS..PS x NS..PS coincide, so both maps are the same function on
    # [-2, 2]^2 (small errors, e.g. ramp tracking) and differ only outside it.
    assert_array_equal(standard_table()[2:5, 2:5], lyapunov_table()[2:5, 2:5])
    assert np.count_nonzero(standard_table() != lyapunov_table()) > 0
    g1, g2 = _grid(81, lim=2.0)
    assert_array_equal(FuzzyPD('standard')(g1, g2), FuzzyPD('lyapunov')(g1, g2))
    g1, g2 = _grid(81, lim=6.0)
    assert np.any(FuzzyPD('standard')(g1, g2) != FuzzyPD('lyapunov')(g1, g2))


@pytest.mark.parametrize('j', range(7))
@pytest.mark.parametrize('i', range(7))
def test_lyapunov_rule_condition(i, j):
    table, notes = lyapunov_rule_report()
    k = table[i, j]
    admissible = [m for m in range(7) if not _violates(i, j, m)]
    if j == 3:
        assert notes[i, j] == 'push'
        assert np.sign(k - 3) == np.sign(i - 3)
    else:
        # No set can satisfy the strict condition exactly when x1 is already at NB/PB and x2
        # has the same sign; then the extreme set in x2's direction is taken.
        impossible = (i == 6 and j > 3) or (i == 0 and j < 3)
        assert (not admissible) == impossible
        if impossible:
            assert notes[i, j] == 'extreme'
            assert k == (6 if j > 3 else 0)
            return
        assert notes[i, j] == 'strict'
        c1, c2, u = PEAKS[i], PEAKS[j], PEAKS[k]
        assert c2 * (c1 - u) < 0
    # Minimal action: no admissible consequent has a smaller |u|.
    assert k in admissible
    assert all(abs(m - 3) >= abs(k - 3) for m in admissible)


def test_lyapunov_notes_cover_every_rule():
    _, notes = lyapunov_rule_report()
    assert set(notes) == {(i, j) for i in range(7) for j in range(7)}


def test_standard_table_violates_only_in_saturated_corners():
    table = standard_table()
    bad = {(SET_NAMES[i], SET_NAMES[j]) for i in range(7) for j in range(7)
           if _violates(i, j, table[i, j])}
    # Documented fact: the six corner rules where x1 is at PB/NB and x2 has the same sign.
    assert bad == {('PB', 'PS'), ('PB', 'PM'), ('PB', 'PB'),
                   ('NB', 'NS'), ('NB', 'NM'), ('NB', 'NB')}
    # They are exactly the rules no set can satisfy, where both tables take the extreme set.
    lyap, notes = lyapunov_rule_report()
    extreme = {(SET_NAMES[i], SET_NAMES[j]) for (i, j), v in notes.items() if v == 'extreme'}
    assert bad == extreme
    for i, j in ((6, 4), (6, 5), (6, 6), (0, 0), (0, 1), (0, 2)):
        assert table[i, j] == lyap[i, j]


# ---------------------------------------------------------------------------------------------
# 5. Errors
# ---------------------------------------------------------------------------------------------

def test_unknown_table_name():
    with pytest.raises(ValueError, match=r"unknown rule table 'fancy'.*'standard', 'lyapunov'"):
        FuzzyPD('fancy')


@pytest.mark.parametrize('shape', [(6, 7), (7, 7, 1), (49,), ()])
def test_wrong_shape_table(shape):
    with pytest.raises(ValueError, match=r'rules must be a 7x7 table; got shape'):
        rule_table(np.zeros(shape, dtype=int))


@pytest.mark.parametrize('bad', [-1, 7, 100])
def test_out_of_range_index(bad):
    table = standard_table()
    table[2, 5] = bad
    with pytest.raises(ValueError, match=r'set indices 0\.\.6 \(NB\.\.PB\)'):
        FuzzyPD(table)


def test_non_integer_index():
    table = standard_table().astype(float)
    table[0, 0] = 0.5
    with pytest.raises(ValueError, match=r'integer set indices'):
        rule_table(table)


def test_unknown_set_name():
    names = _names(SPEC_STANDARD)
    names[1, 1] = 'XL'
    names[4, 0] = 'nb'
    with pytest.raises(ValueError, match=r"unknown set names \['XL', 'nb'\]"):
        FuzzyPD(names)


@pytest.mark.parametrize('bad', [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize('arg', ['x1', 'x2'])
def test_non_finite_input(arg, bad):
    f = FuzzyPD('standard')
    x = np.array([0.0, 1.0, bad])
    args = {'x1': 0.5, 'x2': 0.5, arg: x}
    with pytest.raises(ValueError, match=rf'{arg} contains NaN or infinite values'):
        f.evaluate(args['x1'], args['x2'])


def test_nan_input_to_the_kernel_returns_nan_and_never_hangs():
    # Regression: a NaN once produced an out-of-table index and an endless loop in the
    # compiled kernel, which pytest-timeout cannot interrupt; so run it in a subprocess.
    import subprocess
    import sys
    code = ('import numpy as np\n'
            'from puma_fuzzy_ctc.control.fuzzy import fuzzy_pd, standard_table\n'
            'from puma_fuzzy_ctc.control.laws import ComputedTorqueController\n'
            't = standard_table()\n'
            'print(np.isnan(fuzzy_pd(np.nan, 0.3, t)), np.isnan(fuzzy_pd(0.3, np.nan, t)))\n'
            'c = ComputedTorqueController("lyapunov")\n'
            # the law refuses to return the NaN torque (issue 13): it raises, promptly
            'try:\n'
            '    c.compute([np.nan, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0])\n'
            '    print(False)\n'
            'except ArithmeticError:\n'
            '    print(True)\n')
    res = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ['True', 'True', 'True']
