"""
Tests of the controller's input gate (puma_fuzzy_ctc.control.gate).

The cases are the hostile inputs of issue 13 (a velocity of 1e200, a trajectory at 1e308
or in degrees, one future-stamped state, 10000-name lists, huge trajectories) next to the
ordinary inputs the gate must keep passing (the scenarios, a step, a restarted lockstep
clock). Limits are taken from `puma_fuzzy_ctc.model.limits`, the one table the plant's stops
use too.
"""

import math

import numpy as np
import pytest

from puma_fuzzy_ctc.control.gate import (FUTURE_TOLERANCE, MAX_JOINT_NAMES,
                                         MAX_TRAJECTORY_POINTS, POSITION_MARGIN,
                                         STATE_SPEED_FACTOR, StateGate, check_reference)
from puma_fuzzy_ctc.control.reference import Reference, load_scenario, scenario_names
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS, VELOCITY_LIMITS

J = ('joint_1', 'joint_2', 'joint_3')
NS = 1_000_000_000
NOW = 1_700_000_000 * NS


def _check(gate, q=(0.0, 0.0, 0.0), qd=(0.0, 0.0, 0.0), names=J, stamp=NOW, now=NOW):
    return gate.check(list(names), list(q), list(qd), stamp, now)


def test_good_state_passes_and_gives_our_joints_in_command_order():
    gate = StateGate(J)
    names = ['wrist', 'joint_3', 'joint_1', 'joint_2']
    assert gate.check(names, [9.0, 0.3, 0.1, 0.2], [9.0, -3.0, -1.0, -2.0], NOW, NOW) is None
    assert gate.q == (0.1, 0.2, 0.3) and gate.qd == (-1.0, -2.0, -3.0)


@pytest.mark.parametrize('names, reason', [
    (('joint_1', 'joint_2', 'elbow'), 'names'),
    (('joint_1', 'joint_1', 'joint_3'), 'names'),
    (tuple(f'n{k}' for k in range(MAX_JOINT_NAMES + 1)), 'size'),
])
def test_bad_names_are_refused(names, reason):
    gate = StateGate(J)
    n = len(names)
    assert gate.check(list(names), [0.0] * n, [0.0] * n, NOW, NOW) == reason


def test_long_name_list_is_refused_before_any_matching():
    """
    A 10000-name list (issue 13, item 5) is refused by its length alone.

    Matching never runs for it, so the good state after it still passes.
    """
    gate = StateGate(J)
    assert _check(gate) is None
    matched = gate.names
    hostile = [f'x{k}' for k in range(10000)] + list(J)
    assert gate.check(hostile, [0.0] * 10003, [0.0] * 10003, NOW, NOW) == 'size'
    assert gate.names is matched  # the index map was not rebuilt
    assert _check(gate, stamp=NOW + 1, now=NOW + 1) is None


class _CountingName(str):
    """A joint name that counts how often it is compared or hashed."""

    ops = 0

    def __eq__(self, other):
        _CountingName.ops += 1
        return str.__eq__(self, other)

    def __hash__(self):
        _CountingName.ops += 1
        return str.__hash__(self)


def test_matching_is_linear_in_the_name_count():
    """
    Matching a list of n names costs O(n) name operations, not O(n^2).

    The old matching (``list.count`` per name, ``list.index`` per joint) compared every
    name with every other: 10^8 operations for 10^4 names.
    """
    n = 10000
    names = [_CountingName(f'x{k}') for k in range(n - 3)] + [_CountingName(j) for j in J]
    gate = StateGate(J, max_names=10 ** 6)
    _CountingName.ops = 0
    gate._match(names)
    assert gate.index == (n - 3, n - 2, n - 1)
    assert _CountingName.ops <= 4 * n, _CountingName.ops


@pytest.mark.parametrize('q, qd', [
    ((0.0, float('nan'), 0.0), (0.0, 0.0, 0.0)),
    ((0.0, 0.0, 0.0), (0.0, float('inf'), 0.0)),
    # joint 1 out of bounds, joint 3 not finite: 'nonfinite' comes first in REASONS
    ((100.0, 0.0, float('nan')), (0.0, 0.0, 0.0)),
    ((float('-inf'), 0.0, 0.0), (0.0, 0.0, 0.0)),
])
def test_nonfinite_values_are_refused(q, qd):
    assert _check(StateGate(J), q, qd) == 'nonfinite'


def test_states_beyond_limits_plus_margin_or_speed_bound_are_refused():
    gate = StateGate(J)
    lo, hi = POSITION_LIMITS[1]
    assert _check(gate, (0.0, hi + 0.5 * POSITION_MARGIN, 0.0)) is None
    assert _check(gate, (0.0, hi + 2 * POSITION_MARGIN, 0.0)) == 'bounds'
    assert _check(gate, (0.0, lo - 2 * POSITION_MARGIN, 0.0)) == 'bounds'
    vmax = STATE_SPEED_FACTOR * VELOCITY_LIMITS[2]
    assert _check(gate, qd=(0.0, 0.0, 0.9 * vmax), stamp=NOW + 1, now=NOW + 1) is None
    assert _check(gate, qd=(0.0, 0.0, -1.1 * vmax)) == 'bounds'
    assert _check(gate, qd=(1e200, 0.0, 0.0)) == 'bounds'  # issue 13, item 3


def test_the_simulated_arm_stays_inside_the_speed_bound():
    """
    The speed bound does not refuse what the simulated arm does.

    Peak 3.4 rad/s in a pd step (offline simulate, step scenario), below the smallest bound.
    """
    assert min(STATE_SPEED_FACTOR * v for v in VELOCITY_LIMITS) > 3.4


def test_one_future_stamped_state_does_not_lock_out_the_real_ones():
    """
    One state 0.4 s ahead is refused and the real ones after it pass (issue 13, item 4).

    The old check ordered the real states, 1 ms apart, against the outlier.
    """
    gate = StateGate(J, max_age=0.5)
    t = NOW
    assert _check(gate, stamp=t, now=t) is None
    gate.accept(t)
    assert _check(gate, stamp=t + 400_000_000, now=t) == 'stamp_age'
    for k in range(1, 50):
        s = t + k * 1_000_000
        assert _check(gate, stamp=s, now=s) is None
        gate.accept(s)


def test_a_slightly_early_stamp_is_accepted_and_blocks_at_most_the_tolerance():
    gate = StateGate(J)
    ahead = int(0.5 * FUTURE_TOLERANCE * NS)
    assert _check(gate, stamp=NOW + ahead, now=NOW) is None
    gate.accept(NOW + ahead)
    assert _check(gate, stamp=NOW + 1_000_000, now=NOW + 1_000_000) == 'stamp_order'
    later = NOW + ahead + 1
    assert _check(gate, stamp=later, now=later) is None


def test_order_and_age():
    gate = StateGate(J, max_age=0.5)
    gate.accept(NOW)
    assert _check(gate, stamp=NOW) == 'stamp_order'
    assert _check(gate, stamp=NOW - 1) == 'stamp_order'
    assert _check(gate, stamp=NOW + 10 ** 6, now=NOW + 2 * NS) == 'stamp_age'


def test_a_restarted_lockstep_clock_is_followed():
    """
    A lockstep plant restarting /clock at 0 is a new run, not disorder.

    Its stamps are far behind the last accepted one, and so is the clock.
    """
    gate = StateGate(J)
    gate.accept(5 * NS)
    assert _check(gate, stamp=1_000_000, now=1_000_000) is None


def _ref(times, positions):
    return Reference(times, np.array(positions, dtype=float).reshape(-1, 3))


@pytest.mark.parametrize('name', scenario_names())
def test_the_scenarios_pass(name):
    check_reference(load_scenario(name).reference)


def test_a_step_two_knots_at_one_time_passes():
    check_reference(_ref([0.0, 1.0, 1.0, 2.0], [[0, 0, 0], [0, 0, 0], [1, -1, 1], [1, -1, 1]]))


@pytest.mark.parametrize('positions, times, words', [
    ([[1e308, 0, 0]], [0.0], 'outside the joint limits'),
    ([[90.0, 90.0, 90.0]], [0.0], 'radians'),
    ([[0, 0, 0], [1.0, 0, 0]], [0.0, 0.1], 'speed limits'),
])
def test_bad_trajectories_are_refused(positions, times, words):
    with pytest.raises(UserError, match=words):
        check_reference(_ref(times, positions))


def test_too_many_points_are_refused():
    n = MAX_TRAJECTORY_POINTS + 1
    times = np.arange(n) * 1.0
    with pytest.raises(UserError, match='points'):
        check_reference(_ref(times, np.zeros((n, 3))))


def test_the_law_never_returns_a_nonfinite_torque():
    """
    Issue 13, item 3: offline, compute() with velocities of 1e200 gave NaN; it raises.

    Not a `UserError` (issue 23): a hostile state causes it, not a user's mistake.
    """
    from puma_fuzzy_ctc.control.laws import ComputedTorqueController, NonFiniteTorque
    ctrl = ComputedTorqueController('pd')
    z = (0.0, 0.0, 0.0)
    assert all(math.isfinite(x) for x in ctrl.compute(z, (1.0, 0.0, 0.0), z, z, z))
    with pytest.raises(NonFiniteTorque, match='non-finite torque') as info:
        ctrl.compute(z, (1e200, 1e200, 1e200), z, z, z)
    assert not isinstance(info.value, UserError)


def test_malformed_gains_yaml_is_one_line(tmp_path):
    """Issue 13, item 7: PyYAML's message is nine lines; the gains loader's is one."""
    from puma_fuzzy_ctc.control.gains import load_gains
    bad = tmp_path / 'bad.yaml'
    bad.write_text('gains:\n  pd: {kp: [1, 2\n  kd: x\n')
    with pytest.raises(UserError) as err:
        load_gains(bad, 'pd')
    assert '\n' not in str(err.value) and 'line 3' in str(err.value), str(err.value)
