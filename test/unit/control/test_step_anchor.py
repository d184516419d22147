"""
The controller's step starts a trajectory whose first point is after t = 0 from the state.

joint_trajectory_controller's convention (issue 20 item 2), wired into `ControlStep`: the
first good state the step uses a reference for anchors it at that state's model pose.
Oracles: the straight line from the hand-mapped measured pose to the first point, and the
reference's own knots (no anchor) for a trajectory that starts at t = 0.
"""

from collections import namedtuple

import numpy as np
from numpy.testing import assert_allclose

from puma_fuzzy_ctc.control.joint_map import JointMap
from puma_fuzzy_ctc.control.laws import ComputedTorqueController
from puma_fuzzy_ctc.control.reference import Reference
from puma_fuzzy_ctc.control.step import SEND, ControlStep
from puma_fuzzy_ctc.model.dynamics import Puma560

J = ('joint_1', 'joint_2', 'joint_3')
MS = 1_000_000
NOW = 1_700_000_000_000 * MS
State = namedtuple('State', 'name position velocity stamp_ns')
FIRST = np.array([1.0, -1.0, 1.0])       # the trajectory's first point, at 0.5 s


def _step(joint_map=JointMap()):
    law = ComputedTorqueController('pd')
    return ControlStep(law, Puma560(law.model), J, 0.5, joint_map, 100 * MS, 50 * MS)


def _decide(step, q, stamp):
    state = State(list(J), list(q), [0.0, 0.0, 0.0], stamp)
    assert step.decide(state, stamp, stamp) == (None, SEND)
    return np.array(step.r)


def test_a_first_point_after_zero_starts_from_the_measured_model_pose():
    joint_map = JointMap((0.0, 0.5, -0.2), (1.0, -1.0, 1.0))
    step = _step(joint_map)
    step.set_reference(Reference([0.5, 1.0], [FIRST, FIRST]), 0)
    q_driver = (0.2, 0.9, 0.6)
    q_model = np.array([0.2, -(0.9 - 0.5), 0.6 + 0.2])        # sign * (q - offset)
    assert_allclose(_decide(step, q_driver, NOW), q_model, atol=1e-15)
    # 0.25 s later: half way along the straight line to the first point, wherever the arm is
    r = _decide(step, (0.0, 0.0, 0.0), NOW + 250 * MS)
    assert_allclose(r, q_model + 0.5 * (FIRST - q_model), atol=1e-12)
    assert_allclose(step.rd, (FIRST - q_model) / 0.5, atol=1e-12)
    assert_allclose(_decide(step, (0.0, 0.0, 0.0), NOW + 700 * MS), FIRST, atol=1e-15)


def test_a_trajectory_from_zero_is_followed_as_given():
    step = _step()
    start = np.array([0.3, -0.3, 0.3])
    step.set_reference(Reference([0.0, 1.0], [start, FIRST]), 0)
    assert_allclose(_decide(step, (0.9, 0.5, 0.9), NOW), start, atol=1e-15)


def test_only_the_first_state_anchors_and_a_new_trajectory_anchors_again():
    step = _step()
    step.set_reference(Reference([0.5], [FIRST]), 0)
    q1 = np.array([0.1, 0.2, 0.3])
    _decide(step, q1, NOW)
    r = _decide(step, (0.5, 0.5, 0.5), NOW + 100 * MS)     # not re-anchored here
    assert_allclose(r, q1 + 0.2 * (FIRST - q1), atol=1e-12)
    # a new trajectory (stamped zero): starts at the next state, from its pose
    step.set_reference(Reference([0.5], [FIRST]), 0)
    q2 = np.array([0.4, -0.4, 0.4])
    assert_allclose(_decide(step, q2, NOW + 200 * MS), q2, atol=1e-15)


def test_a_refused_state_does_not_anchor():
    step = _step()
    step.set_reference(Reference([0.5], [FIRST]), 0)
    bad = State(list(J), [float('nan'), 0.0, 0.0], [0.0, 0.0, 0.0], NOW)
    assert step.decide(bad, NOW, NOW)[0] == 'nonfinite'
    q = np.array([0.1, 0.1, 0.1])
    assert_allclose(_decide(step, q, NOW + MS), q, atol=1e-15)
