"""Closed loops with friction, sensor noise and delay; the equal-effort comparison."""

import numpy as np
import pytest

from puma_fuzzy_ctc.control import ComputedTorqueController, default_gains, load_scenario
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.evaluation.effort import effort, equal_effort, scaled_gains
from puma_fuzzy_ctc.evaluation.robustness import (CORKE_FRICTION, Perturbation,
                                                  robustness_table, simulate_perturbed)
from puma_fuzzy_ctc.simulation.real_arm import load_real_arm
from puma_fuzzy_ctc.simulation.simulate import simulate

SCN = load_scenario('step', duration=0.3)


def test_no_perturbation_is_the_offline_simulation():
    res = simulate_perturbed(SCN, 'flc', perturbations=[Perturbation()])
    ref = simulate(SCN, 'flc')
    np.testing.assert_array_equal(res.q[0], ref.q)
    np.testing.assert_array_equal(res.tau[0], ref.tau)


def test_the_shipped_real_arm_friction_is_corkes():
    """config/puma560_real_arm.yaml holds the same values, to its 6 significant figures."""
    arm = load_real_arm()
    np.testing.assert_allclose(arm.friction['viscous'], CORKE_FRICTION['B'], rtol=1e-5)
    np.testing.assert_allclose(arm.friction['coulomb_pos'], CORKE_FRICTION['tc_pos'],
                               rtol=1e-5)
    np.testing.assert_allclose(arm.friction['coulomb_neg'],
                               -np.array(CORKE_FRICTION['tc_neg']), rtol=1e-5)


def test_friction_values_are_corkes_referred_to_the_links():
    gear = np.array([-62.6111, 107.815, -53.7063])
    np.testing.assert_allclose(CORKE_FRICTION['B'], np.array([1.48e-3, 0.817e-3, 1.38e-3])
                               * gear ** 2)
    np.testing.assert_allclose(CORKE_FRICTION['tc_pos'], [0.395 * 62.6111, 0.126 * 107.815,
                                                          0.132 * 53.7063])
    assert all(x < 0 for x in CORKE_FRICTION['tc_neg'])


def test_friction_slows_an_unactuated_fall():
    # with zero gains a pd controller still compensates gravity with its model; friction
    # then is the only torque left: a moving joint must slow down more than without it
    scn = load_scenario('ramp', duration=0.2)
    free, fric = simulate_perturbed(scn, 'pd', perturbations=[Perturbation(),
                                                              Perturbation(friction=True)]).q
    assert np.all(np.abs(free[-1] - scn.q0) > np.abs(fric[-1] - scn.q0))


@pytest.mark.parametrize('delay', [1, 2])
def test_delay_applies_the_command_of_an_earlier_tick(delay):
    """The drive applies at tick k what the controller computed at tick k - delay."""
    res = simulate_perturbed(SCN, 'pd', perturbations=[Perturbation(delay=delay)])
    ctrl = ComputedTorqueController('pd')
    for k in (delay, 50, 200):
        j = k - delay
        expected = ctrl.compute(res.q[0, j], res.qd[0, j], res.q_ref[j], res.qd_ref[j],
                                res.qdd_ref[j])
        np.testing.assert_allclose(res.tau[0, k], expected, rtol=1e-12, atol=1e-9)
    # before the first command arrives the drive holds (gravity at the start pose)
    assert res.events['holds'][0] == delay


def test_noise_is_seeded_and_reaches_the_controller():
    perts = [Perturbation(noise_q=1e-3, seed=1), Perturbation(noise_q=1e-3, seed=1),
             Perturbation(noise_q=1e-3, seed=2), Perturbation()]
    res = simulate_perturbed(SCN, 'lyapunov', perturbations=perts)
    np.testing.assert_array_equal(res.tau[0], res.tau[1])
    assert not np.array_equal(res.tau[0], res.tau[2])
    assert not np.array_equal(res.tau[0], res.tau[3])


def test_bad_perturbations():
    with pytest.raises(UserError, match='delay must be a whole number of ticks'):
        Perturbation(delay=0.5)
    with pytest.raises(UserError, match='noise standard deviations must be >= 0'):
        Perturbation(noise_q=-1.0)


def test_robustness_table_rows():
    rows = robustness_table({'pd': default_gains('pd')}, [SCN], noise_seeds=(0, 1))
    names = [r['condition'] for r in rows]
    assert 'friction' in names and 'noise' in names
    noisy = next(r for r in rows if r['condition'] == 'noise')
    assert noisy['runs'] == 2 and all(s > 0 for s in noisy['iae_std'])


def test_scaled_gains_scale_the_whole_outer_loop():
    g = scaled_gains('pd', default_gains('pd'), [1.0, 2.0])
    np.testing.assert_allclose(g['kp'][1], 2 * np.array(default_gains('pd').kp))
    np.testing.assert_allclose(g['kd'][1], 2 * np.array(default_gains('pd').kd))
    f = scaled_gains('flc', default_gains('flc'), 0.5)
    np.testing.assert_allclose(f['ku'], 0.5 * np.array(default_gains('flc').ku))
    np.testing.assert_allclose(f['kp'], default_gains('flc').kp)


def test_equal_effort_matches_the_target():
    scn = load_scenario('ramp', duration=1.0)
    res = equal_effort(scn, ('pd', 'flc'))
    target = res['target']
    assert target == pytest.approx(float(effort(simulate(scn, 'pd'))))
    for m in ('pd', 'flc'):
        assert res['modes'][m]['effort'] == pytest.approx(target, rel=2e-3)
    assert res['modes']['pd']['c'] == pytest.approx(1.0, rel=1e-3)
