"""
Tests of the approach planner (puma_fuzzy_ctc.control.approach) and of `anchored`.

Oracles: the rest-to-rest minimum time written here from the kinematics of a trapezoid
(t = D / v + v / a when the cruise speed is reached, 2 sqrt(D / a) otherwise); the speed
bound 0.5 x model/limits.py's VELOCITY_LIMITS (the URDF's, checked in
test/packaging/test_urdf.py); finite differences of the knots for speeds and accelerations.
"""

import math

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from puma_fuzzy_ctc.control.approach import (DEFAULT_APPROACH_ACCELERATION, KNOT_SPACING,
                                             approach_duration, approach_knots, plan_approach,
                                             trapezoid)
from puma_fuzzy_ctc.control.gate import check_reference
from puma_fuzzy_ctc.control.reference import Reference, anchored
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.limits import VELOCITY_LIMITS

HALF = 0.5 * np.array(VELOCITY_LIMITS)
A = DEFAULT_APPROACH_ACCELERATION
# The acceptance pose of issue 20 and the step scenario's target, a long move on every
# joint, and one where only joint 2 moves (the other joints' distances are zero).
CASES = [((0.5, -0.8, 0.4), (1.0, -1.0, 1.0)),
         ((-2.0, 0.5, 3.0), (2.0, -3.0, -0.5)),
         ((0.3, 0.0, 0.2), (0.3, -1.2, 0.2))]
# Rounding of the knot arithmetic: positions are O(1) rad, differences over 20 ms steps
# divide rounding (1e-15) by 0.02 s twice: 1e-9 rad/s^2 is far above it and far below any
# real violation (a profile 1 % too steep is 1e-2 rad/s^2 over).
TOL = 1e-9


def _speeds(ref):
    return np.diff(ref.positions, axis=0) / np.diff(ref.times)[:, None]


def _accels(ref):
    v = _speeds(ref)
    mid = (ref.times[2:] - ref.times[:-2]) / 2.0
    return np.diff(v, axis=0) / mid[:, None]


def _oracle_time(distance, speed, accel):
    if distance == 0.0:
        return 0.0
    if distance >= speed * speed / accel:
        return distance / speed + speed / accel
    return 2.0 * math.sqrt(distance / accel)


@pytest.mark.parametrize('start, target', CASES)
def test_endpoints_and_the_hold_after(start, target):
    plan = plan_approach(start, target)
    assert plan.times[0] == 0.0
    assert_array_equal(plan.positions[0], start)
    assert_array_equal(plan.positions[-1], target)
    q, qd, _ = plan.sample(plan.times[-1] + 1.0)
    assert_array_equal(q, target)
    assert_array_equal(qd, 0.0)


@pytest.mark.parametrize('start, target', CASES)
def test_duration_is_the_slowest_joints_minimum_time(start, target):
    dist = np.abs(np.subtract(target, start))
    expected = max(_oracle_time(d, v, A) for d, v in zip(dist, HALF))
    assert approach_duration(start, target) == pytest.approx(expected, rel=1e-12)
    assert plan_approach(start, target).times[-1] == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize('start, target', CASES)
def test_speeds_within_half_the_limits_and_accelerations_within_the_bound(start, target):
    plan = plan_approach(start, target)
    v = _speeds(plan)
    assert np.all(np.abs(v) <= HALF + TOL), np.abs(v).max(axis=0)
    assert np.all(np.abs(_accels(plan)) <= A + TOL)
    # the first and last segments start and end near rest: one knot step of acceleration
    gap = np.diff(plan.times)
    assert np.all(np.abs(v[0]) <= A * gap[0] + TOL)
    assert np.all(np.abs(v[-1]) <= A * gap[-1] + TOL)
    # the slowest joint uses its speed bound or its acceleration bound (the plan is not
    # needlessly slow): within one knot step's change of speed
    assert np.any(np.abs(v).max(axis=0) >= HALF - A * KNOT_SPACING) or \
        np.isclose(np.abs(_accels(plan)).max(), A)


@pytest.mark.parametrize('start, target', CASES)
def test_no_step_knots_and_motion_is_monotone_per_joint(start, target):
    plan = plan_approach(start, target)
    assert np.all(np.diff(plan.times) > 0.0)            # no two knots share a time
    assert np.diff(plan.times).max() <= KNOT_SPACING + 1e-12
    direction = np.sign(np.subtract(target, start))
    assert np.all(np.diff(plan.positions, axis=0) * direction >= -TOL)
    # the controller's own trajectory check accepts it (limits, speeds, point count)
    check_reference(plan)


def test_joints_are_time_synchronised():
    """Every moving joint starts at t = 0 and arrives at the same planned time."""
    plan = plan_approach(*CASES[1])
    moving = np.abs(plan.positions - plan.positions[-1]) > 1e-12
    last_moving = [np.flatnonzero(moving[:, j]).max() for j in range(3)]
    assert last_moving == [plan.times.size - 2] * 3   # all arrive at the last knot
    assert np.all(np.abs(plan.positions[1] - plan.positions[0]) > 0.0)


def test_trapezoid_covers_the_distance_in_the_duration():
    """Closed form: ramp up, cruise, ramp down cover v (T - v / a)."""
    for distance, duration in [(0.6, 1.6), (2.0, 5.0), (0.2, 1.5)]:
        speed, ramp = trapezoid(distance, duration, A)
        assert speed * (duration - speed / A) == pytest.approx(distance, rel=1e-12)
        assert ramp == pytest.approx(speed / A)
        assert 2 * ramp <= duration + 1e-12


def test_a_zero_move_holds_the_target():
    plan = plan_approach((0.1, 0.2, 0.3), (0.1, 0.2, 0.3))
    assert_array_equal(plan.positions, [[0.1, 0.2, 0.3]] * 2)
    assert plan.times[1] > 0.0


def test_bad_bounds_are_one_line_errors():
    with pytest.raises(UserError, match='acceleration'):
        plan_approach((0, 0, 0), (1, 1, 1), accel=0.0)
    with pytest.raises(UserError, match='speed fraction'):
        plan_approach((0, 0, 0), (1, 1, 1), speed_fraction=1.5)
    with pytest.raises(UserError, match='target'):
        plan_approach((0, 0, 0), (1, 1))


# --- anchored: joint_trajectory_controller's convention --------------------------------------

def test_knots_without_the_first_start_after_zero_and_anchor_back_to_the_plan():
    """Anchored at the planned start, the published knots are the plan again, exactly."""
    start, target = CASES[0]
    plan = plan_approach(start, target)
    published = approach_knots(plan)
    assert published.times[0] > 0.0
    again = anchored(published, start)
    assert_array_equal(again.times, plan.times)
    assert_array_equal(again.positions, plan.positions)


def test_anchored_interpolates_from_the_measured_pose_to_the_first_point():
    ref = Reference([0.5, 1.0], [[1.0, -1.0, 1.0], [1.0, -1.0, 1.0]])
    q_meas = np.array([0.2, -0.4, 0.6])
    out = anchored(ref, q_meas)
    for t in (0.0, 0.1, 0.25, 0.5, 2.0):
        # oracle: the straight line from q_meas at t = 0 to the first point at t = 0.5
        expected = q_meas + (np.array([1.0, -1.0, 1.0]) - q_meas) * min(t / 0.5, 1.0)
        assert_allclose(out.sample(t)[0], expected, atol=1e-15)
    assert_allclose(out.sample(0.25)[1], (np.array([1.0, -1.0, 1.0]) - q_meas) / 0.5)


def test_a_trajectory_starting_at_zero_is_not_anchored():
    ref = Reference([0.0, 1.0], [[0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    assert anchored(ref, (0.5, 0.5, 0.5)) is ref


def test_anchored_refuses_a_bad_measured_pose():
    ref = Reference([0.5], [[1.0, 1.0, 1.0]])
    with pytest.raises(UserError):
        anchored(ref, (0.1, 0.2))
    with pytest.raises(UserError):
        anchored(ref, (0.1, float('nan'), 0.2))


# --- the approach in closed loop, offline (issue 20 item 2's bar, before the ROS test) ------

@pytest.mark.parametrize('mode', ['pd', 'flc', 'lyapunov'])
def test_closed_loop_approach_meets_the_bar_where_the_step_does_not(mode):
    """
    From (0.5, -0.8, 0.4) rad: |tau - G(q)| <= 25 % of each limit, speeds <= half the limits.

    The closed-form plant (simulation/simulate.py, the plant node's drive) with the mode's
    default gains; G(q) of the plant's own pose from the dynamics model. The target is
    reached within 2 % of the move by the planned time + 1 s. The same loop on a step
    from rest at t = 0 breaks the torque bar (the contrast that makes the test mean
    something): measured 0.89-1.0 of joint 1's limit.
    """
    from puma_fuzzy_ctc.control.reference import Scenario, step
    from puma_fuzzy_ctc.model.dynamics import Puma560
    from puma_fuzzy_ctc.model.limits import TORQUE_LIMITS
    from puma_fuzzy_ctc.simulation.simulate import simulate

    q0, target = np.array(CASES[0][0]), np.array(CASES[0][1])
    plan = plan_approach(q0, target)
    arm = Puma560()

    def run(reference, duration):
        res = simulate(Scenario('approach', 'step', {}, reference, q0, duration), mode=mode)
        q, qd, tau = (np.asarray(x).reshape(-1, 3) for x in (res.q, res.qd, res.tau))
        g = np.array([arm.gravity(x) for x in q[:len(tau)]])
        return q, qd, np.abs(tau - g) / np.array(TORQUE_LIMITS)

    q, qd, load = run(plan, plan.times[-1] + 1.0)
    assert load.max() <= 0.25, load.max(axis=0)
    assert np.all(np.abs(qd) <= HALF), np.abs(qd).max(axis=0)
    assert np.all(np.abs(q[-1] - target) <= 0.02 * np.abs(target - q0))
    _, _, step_load = run(step(q0, target), 1.0)
    assert step_load.max() > 0.25
