"""
The reference node's approach (config/puma560_hardware.yaml's ``approach: true``), for real.

The node waits for a ``joint_states`` message, plans from that pose (driver angles mapped to
the model's with ``joint_signs``) to the scenario's target, and publishes the plan without
its first knot, latched. Oracles: the pose the test published, mapped by hand; the step
scenario's target read from config/scenarios.yaml; half of model/limits.py's speed limits.
Domain ids 141-160 (the other ROS test files use 1-140 and 161-230); bounded waits; every
process stopped at the end.
"""

import itertools
import os

import numpy as np
from numpy.testing import assert_allclose
import pytest
import yaml

from _peer import Peer, start_node
from puma_fuzzy_ctc.control.reference import anchored
from puma_fuzzy_ctc.model.limits import VELOCITY_LIMITS
from puma_fuzzy_ctc.resources import config_path

_IDS = itertools.count()
JOINTS = ['joint_1', 'joint_2', 'joint_3']
# where the arm stands, in the driver's angles; joint 1 counts the other way (sign -1)
DRIVER_POSE = (-0.5, -0.8, 0.4)
MODEL_POSE = np.array([0.5, -0.8, 0.4])


@pytest.fixture
def domain_id():
    """Return a domain id in 141..160, distinct for each test of this session."""
    return 141 + (os.getpid() * 3 + next(_IDS)) % 20


def _target():
    data = yaml.safe_load(config_path('scenarios.yaml').read_text())
    return np.array(data['scenarios']['step']['target'], dtype=float)


def test_reference_plans_from_the_first_state_and_leaves_the_start_to_the_controller(
        tmp_path, domain_id, procs, monkeypatch):
    from trajectory_msgs.msg import JointTrajectory

    from puma_fuzzy_ctc.nodes.convert import trajectory_to_reference
    from puma_fuzzy_ctc.nodes.qos import trajectory_qos

    procs.append(start_node('reference', domain_id, tmp_path, 'approach:=true',
                            'scenario:=step', 'joint_signs:=[-1.0, 1.0, 1.0]'))
    peer = Peer(domain_id, monkeypatch)
    got = []
    peer.node.create_subscription(JointTrajectory, 'reference/trajectory', got.append,
                                  trajectory_qos())
    try:
        peer.wait_for(lambda: peer.state_pub.get_subscription_count() >= 1, 30, procs,
                      'the reference node subscribed to joint_states')
        peer.spin(0.5)
        assert not got                   # nothing is published before a state came
        peer.wait_for(lambda: peer.publish_state(DRIVER_POSE) and got, 30, procs,
                      'the approach trajectory')
        ref, start_ns = trajectory_to_reference(got[-1], JOINTS)
        assert start_ns == 0             # starts when the controller takes it up
        assert ref.times[0] > 0.0        # joint_trajectory_controller: from the measured state
        assert_allclose(ref.positions[-1], _target(), atol=1e-12)
        plan = anchored(ref, MODEL_POSE)
        speeds = np.abs(np.diff(plan.positions, axis=0)) / np.diff(plan.times)[:, None]
        assert np.all(speeds <= 0.5 * np.array(VELOCITY_LIMITS) + 1e-9)
        # anchored at the pose the test published, the first segment is as gentle as the
        # rest (starting from rest at 1 rad/s^2); anchored at the driver's unmapped angle it
        # would jump 1 rad in one knot step
        assert np.all(speeds[0] <= 1.0 * ref.times[0] + 1e-9)
        wrong = anchored(ref, DRIVER_POSE)
        assert np.abs(np.diff(wrong.positions[:2], axis=0)).max() > 0.9
        # one plan only: later states (the arm moving) do not replace it
        n = len(got)
        for _ in range(20):
            peer.publish_state((0.0, 0.0, 0.0))
            peer.spin(0.02)
        peer.spin(0.5)
        assert len(got) == n
    finally:
        peer.close()
