"""
The controller's step (control/step.py), in process, without ROS.

The cases are those the controller node handles: good states, every refusal reason, a
non-finite torque from a hostile state, no reference yet, the resend window, a stall of the
states (stale, the repeated gravity hold) and the recovery, with a joint map that flips
signs. Oracles: the law's torque from `ComputedTorqueController.compute` called directly on
the hand-mapped model angles and a reference sampled with `Reference.sample` (the numpy
path, not the step's `Reference.at`); the hold from Pinocchio's gravity of the package's
URDF (independent of the closed form; within 3 % of max |G|, the uncertainty of the fitted
gravity constants, test/packaging/test_urdf.py).
"""

from collections import namedtuple
from pathlib import Path

import numpy as np
import pinocchio
import pytest

from puma_fuzzy_ctc.control.joint_map import JointMap
from puma_fuzzy_ctc.control.laws import ComputedTorqueController
from puma_fuzzy_ctc.control.reference import Reference
from puma_fuzzy_ctc.control.step import COUNTS, RESEND, SEND, ControlStep
from puma_fuzzy_ctc.model.dynamics import Puma560

URDF = Path(__file__).resolve().parents[3] / 'urdf' / 'puma560.urdf'
J = ('joint_1', 'joint_2', 'joint_3')
MS = 1_000_000
NOW = 1_700_000_000_000 * MS
TIMEOUT = 100 * MS
HOLD = 50 * MS
State = namedtuple('State', 'name position velocity stamp_ns')
SIGNS = (1.0, -1.0, 1.0)
OFFSETS = (0.0, 0.5, -0.2)


def _step(mode='pd', joint_map=JointMap(), hold=HOLD, reference=True):
    law = ComputedTorqueController(mode)
    s = ControlStep(law, Puma560(law.model), J, 0.5, joint_map, TIMEOUT, hold)
    if reference:
        s.set_reference(Reference([0.0, 1.0], [[0.0, 0.0, 0.0], [0.5, -0.5, 0.5]]), 0)
    return s


def _state(q=(0.1, 0.2, 0.3), qd=(0.0, 0.0, 0.0), stamp=NOW, names=J):
    return State(list(names), list(q), list(qd), stamp)


def _pin_gravity(q):
    model = pinocchio.buildModelFromUrdf(str(URDF))
    return pinocchio.computeGeneralizedGravity(model, model.createData(), np.asarray(q))


@pytest.mark.parametrize('mode', ['pd', 'flc', 'lyapunov'])
@pytest.mark.parametrize('joint_map', [JointMap(), JointMap(OFFSETS, SIGNS)])
def test_a_good_state_gives_the_law_torque_in_the_drivers_signs(mode, joint_map):
    step = _step(mode, joint_map)
    q_drv, qd_drv = (0.1, 0.7, 0.1), (0.2, -0.3, 0.4)
    assert step.decide(_state(q_drv, qd_drv, NOW), NOW, 0) == (None, SEND)
    t = 0.25   # the trajectory starts at the first state it is used for
    assert step.decide(_state(q_drv, qd_drv, NOW + 250 * MS), NOW + 250 * MS, 1) == \
        (None, SEND)
    # hand-mapped: q_model = sign * (q_driver - offset), qd_model = sign * qd_driver
    s, o = np.array(joint_map.signs), np.array(joint_map.offsets)
    q, qd = s * (np.array(q_drv) - o), s * np.array(qd_drv)
    r, rd, rdd = Reference([0.0, 1.0], [[0.0, 0.0, 0.0], [0.5, -0.5, 0.5]]).sample(t)
    tau_model = ComputedTorqueController(mode).compute(tuple(q), tuple(qd), tuple(r),
                                                       tuple(rd), tuple(rdd))
    np.testing.assert_allclose(step.tau, s * np.array(tau_model), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(step.r, r, atol=1e-15)
    assert step.n['cycles'] == 2 and not step.stale


def test_a_stamped_trajectory_starts_at_its_stamp():
    step = _step(reference=False)
    step.set_reference(Reference([0.0, 1.0], [[0.0] * 3, [1.0] * 3]), NOW - 500 * MS)
    step.decide(_state(stamp=NOW), NOW, 0)
    assert step.r == pytest.approx((0.5, 0.5, 0.5))


@pytest.mark.parametrize('state, reason', [
    (_state(q=(float('nan'), 0.0, 0.0)), 'nonfinite'),
    (_state(qd=(0.0, float('inf'), 0.0)), 'nonfinite'),
    (_state(q=(0.0, 9.0, 0.0)), 'bounds'),
    (State(list(J), [0.0, 0.1], [0.0] * 3, NOW), 'lengths'),
    (_state(names=('joint_1', 'joint_2', 'elbow')), 'names'),
    (_state(names=[f'n{k}' for k in range(300)]), 'size'),
    (_state(stamp=NOW + 2_000 * MS), 'stamp_age'),
])
def test_a_refused_state_is_counted_and_answered_with_the_last_good_command(state, reason):
    step = _step()
    step.decide(_state(stamp=NOW - MS), NOW, 0)
    good = step.tau
    assert step.decide(state, NOW, TIMEOUT) == (reason, RESEND)   # within the timeout
    assert step.tau == good
    assert step.n['rejected_states'] == step.n[f'rejected_{reason}'] == 1
    assert step.n['resent_commands'] == 1 and step.n['cycles'] == 1


def test_a_state_too_old_for_the_clock_is_refused():
    assert _step().decide(_state(stamp=NOW - 2_000 * MS), NOW, 0) == ('stamp_age', None)


def test_a_state_older_than_the_last_good_one_is_out_of_order():
    step = _step()
    step.decide(_state(stamp=NOW), NOW, 0)
    assert step.decide(_state(stamp=NOW - MS), NOW, 1)[0] == 'stamp_order'


def test_no_resend_after_the_timeout_nor_before_a_first_command():
    step = _step()
    bad = _state(q=(float('nan'), 0.0, 0.0))
    assert step.decide(bad, NOW, 0) == ('nonfinite', None)    # nothing sent yet
    step.decide(_state(stamp=NOW), NOW, 0)
    assert step.decide(bad, NOW, TIMEOUT + 1) == ('nonfinite', None)


def test_a_nonfinite_torque_from_a_hostile_state_is_refused_not_raised():
    """Velocities of 1e200 pass no gate bound here (the gate is widened) but break the law."""
    step = _step()
    step.gate._vmax = (float('inf'),) * 3
    step.decide(_state(stamp=NOW - MS), NOW, 0)
    good = step.tau
    assert step.decide(_state(qd=(1e200, 1e200, 1e200)), NOW, 1) == ('torques', RESEND)
    assert step.tau == good and step.n['rejected_torques'] == 1


def test_without_a_reference_the_state_waits_and_is_answered_when_one_comes():
    step = _step(reference=False)
    first = _state()
    assert step.decide(first, NOW, 0) == (None, None)
    assert step.n['without_reference'] == 1
    assert step.set_reference(Reference([0.0], [[0.0] * 3]), 0) is first
    assert step.pending is None


@pytest.mark.parametrize('joint_map', [JointMap(), JointMap(OFFSETS, SIGNS)])
@pytest.mark.parametrize('q', [(0.0, 0.0, 0.0), (0.3, -0.8, 0.4), (1.0, -2.0, 2.5)])
def test_the_hold_is_the_gravity_torque_of_the_last_good_state(joint_map, q):
    step = _step(joint_map=joint_map)
    s, o = np.array(joint_map.signs), np.array(joint_map.offsets)
    q_drv = s * np.array(q) + o          # the driver's reading of model pose q
    assert step.decide(_state(tuple(q_drv)), NOW, 0) == (None, SEND)
    g = _pin_gravity(q)
    got = np.array(step.hold())
    assert np.abs(s * got - g).max() <= 0.03 * np.abs(g).max() + 1e-9, (got, g)
    assert step.n['hold_commands'] == 1


def test_the_hold_is_clamped_to_the_torque_limits():
    step = _step()
    lim = np.array([1.0, 2.0, 0.5])
    step.law.limits = lim
    q = (0.0, 0.4, 0.3)
    step.decide(_state(q), NOW, 0)
    g = _pin_gravity(q)
    got = np.array(step.hold())
    big = np.abs(g) > 1.1 * lim            # joints 2 and 3 here, by far (Pinocchio's G)
    assert big[1] and big[2] and not big[0]
    np.testing.assert_array_equal(got[big], np.sign(g[big]) * lim[big])
    assert np.all(np.abs(got) <= lim)


def test_no_hold_without_a_good_state():
    step = _step()
    assert step.hold() is None
    assert step.tick(10 * TIMEOUT) is None and step.n['stale_events'] == 0


@pytest.mark.parametrize('timeout_ms', [20, 100, 500])
def test_stale_hold_starts_at_the_first_check_past_the_timeout_and_repeats(timeout_ms):
    step = _step()
    step.timeout_ns = timeout_ms * MS
    step.decide(_state(stamp=NOW), NOW, 0)
    law_tau = step.tau
    assert step.tick(timeout_ms * MS) is None and not step.stale   # exactly at: not yet
    hold = step.tick(timeout_ms * MS + 1)
    assert hold is not None and step.stale and step.n['stale_events'] == 1
    assert hold != law_tau
    # repeated every HOLD while stale, checked on a 5 ms timer
    sent = [hold]
    t0 = timeout_ms * MS + 1
    for k in range(1, 61):
        h = step.tick(t0 + k * 5 * MS)
        if h is not None:
            sent.append(h)
    assert len(sent) == 1 + (60 * 5) // 50
    assert all(h == hold for h in sent)
    assert step.n['stale_events'] == 1 and step.n['hold_commands'] == len(sent)


def test_no_stale_hold_with_hold_period_zero():
    step = _step(hold=0)
    step.decide(_state(stamp=NOW), NOW, 0)
    assert step.tick(TIMEOUT + 1) is None and step.stale and step.n['hold_commands'] == 0


def test_refused_states_while_stale_are_not_answered():
    step = _step()
    step.decide(_state(stamp=NOW), NOW, 0)
    step.tick(TIMEOUT + 1)
    assert step.decide(_state(q=(float('nan'), 0, 0)), NOW, TIMEOUT + 2)[1] is None


@pytest.mark.parametrize('mode', ['pd', 'lyapunov'])
def test_the_next_good_state_resumes_with_the_laws_own_torque(mode):
    """No memory in the law: after a hold the command is what it is without the stall."""
    step, fresh = _step(mode), _step(mode)
    step.decide(_state(stamp=NOW), NOW, 0)
    fresh.decide(_state(stamp=NOW), NOW, 0)
    step.tick(TIMEOUT + 1)
    later = _state((0.12, 0.18, 0.33), (0.1, -0.1, 0.0), NOW + 300 * MS)
    assert step.decide(later, NOW + 300 * MS, TIMEOUT + 2) == (None, SEND)
    fresh.decide(later, NOW + 300 * MS, TIMEOUT + 2)
    assert step.tau == fresh.tau
    assert not step.stale and step.n['recoveries'] == 1
    assert step.tick(TIMEOUT + 3) is None


def test_restart_forgets_the_good_state():
    step = _step()
    step.decide(_state(stamp=NOW), NOW, 0)
    step.restart()
    assert step.stale and not step.went_stale()
    assert step.decide(_state(q=(float('nan'), 0, 0), stamp=NOW + MS), NOW, 1)[1] is None
    assert step.tick(10 * TIMEOUT) is None


def test_the_counts_are_the_documented_ones():
    assert set(_step().n) == set(COUNTS)
