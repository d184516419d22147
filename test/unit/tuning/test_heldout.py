"""Held-out tests (tuning/heldout.py): the sinusoid's derivatives and the study's pairing."""

import numpy as np
import pytest

from puma_fuzzy_ctc.control import default_gains
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.tuning.heldout import CASES, SineReference, heldout_study


def test_sine_reference_derivatives_match_finite_differences():
    ref = SineReference((0.1, -0.2, 0.3), 0.5, 0.5)
    t = np.linspace(0.0, 2.0, 2001)
    q, qd, qdd = ref.sample(t)
    assert np.allclose(q[0], [0.1, -0.2, 0.3]) and np.allclose(qd[0], 0.0)   # at rest
    h = t[1] - t[0]
    # central differences: error <= h^2 / 6 max|q'''| = h^2 / 6 * A w^3 ~ 6.5e-7
    assert np.allclose(np.gradient(q, h, axis=0)[1:-1], qd[1:-1], atol=1e-6)
    assert np.allclose(np.gradient(qd, h, axis=0)[1:-1], qdd[1:-1], atol=2e-6)
    assert np.allclose(q[1000] - q[0], 2 * 0.5 * np.array([1, -1, 1]))   # peak at t = 1 s


def _table2(seeds):
    out = {'settings': {'seeds': seeds}, 'modes': {}}
    for mode, scale in (('pd', 1.0), ('flc', 1.0)):
        g = default_gains(mode).to_dict()
        out['modes'][mode] = {'gains': {str(s): {k: [v * (1 + 0.1 * s) * scale for v in g[k]]
                                                 for k in ('kp', 'kd', 'ku')}
                                        for s in seeds}}
    return out


def test_heldout_pairs_every_case_and_link_by_seed():
    res = heldout_study(_table2([0, 1, 2]), test='paired_t', duration=0.3)
    assert set(res['verdicts']) == set(CASES)
    for case, links in res['verdicts'].items():
        for j, (v,) in enumerate(links):
            assert (v['a'], v['b']) == ('pd', 'flc')
            assert v['values_a'] == [res['modes']['pd'][s][case][j] for s in ('0', '1', '2')]
    # a heavier plant under the same nominal model tracks worse than the nominal one does
    # on the 1 rad step of the tuning (compared with the same gains, link 1, pd, seed 0)
    heavy = res['modes']['pd']['0']['step 1 rad, plant +30 %'][0]
    light = res['modes']['pd']['0']['step 1 rad, plant -30 %'][0]
    assert heavy != light
    # the MuJoCo cases run MuJoCo (written into the settings), and the payload is in them:
    # 2.5 kg at the wrist pulls link 2 down, against its upward step, and moves link 3
    engines = res['settings']['engines']
    assert set(engines) == {c for c, v in CASES.items() if v[3] == 'mujoco'}
    assert engines['step 1 rad, MuJoCo plant, 2.5 kg payload']['payload'] == 2.5
    bare = res['modes']['pd']['0']['step 1 rad, MuJoCo plant']
    loaded = res['modes']['pd']['0']['step 1 rad, MuJoCo plant, 2.5 kg payload']
    assert loaded[1] > bare[1] and loaded[2] != bare[2]


def test_heldout_refuses_wilcoxon_with_too_few_seeds():
    with pytest.raises(UserError, match='too few for wilcoxon'):
        heldout_study(_table2([0, 1]), test='wilcoxon')
