"""
The reference node's approach (config/puma560_hardware.yaml's ``approach: true``), for real.

The node waits for a ``joint_states`` message, plans from that pose (driver angles mapped to
the model's with ``joint_signs``) to the scenario's target, and publishes the plan without
its first knot, latched. Oracles: the pose the test published, mapped by hand; the step
scenario's target read from config/scenarios.yaml; half of model/limits.py's speed limits.
Domain ids: this module's row of test/ros/harness.py's DOMAINS; bounded waits; every
process stopped at the end.
"""

import numpy as np
from numpy.testing import assert_allclose
import yaml

from harness import Probe, start_node
from puma_fuzzy_ctc.control.reference import anchored
from puma_fuzzy_ctc.model.limits import VELOCITY_LIMITS
from puma_fuzzy_ctc.resources import config_path

JOINTS = ['joint_1', 'joint_2', 'joint_3']
# where the arm stands, in the driver's angles; joint 1 counts the other way (sign -1)
DRIVER_POSE = (-0.5, -0.8, 0.4)
MODEL_POSE = np.array([0.5, -0.8, 0.4])


def _target():
    data = yaml.safe_load(config_path('scenarios.yaml').read_text())
    return np.array(data['scenarios']['step']['target'], dtype=float)


def _subscribers(probe, topic):
    return {i.node_name for i in probe.node.get_subscriptions_info_by_topic(topic)}


def _publishers(probe, topic):
    return {i.node_name for i in probe.node.get_publishers_info_by_topic(topic)}


def test_reference_plans_from_the_first_state_and_leaves_the_start_to_the_controller(
        tmp_path, domain_id, procs, monkeypatch):
    from trajectory_msgs.msg import JointTrajectory

    from puma_fuzzy_ctc.nodes.convert import trajectory_to_reference
    from puma_fuzzy_ctc.nodes.qos import trajectory_qos

    procs.append(start_node('reference', domain_id, tmp_path,
                            {'approach': True, 'scenario': 'step',
                             'joint_signs': [-1.0, 1.0, 1.0]}))
    peer = Probe(domain_id, monkeypatch)
    got = []
    peer.node.create_subscription(JointTrajectory, 'reference/trajectory', got.append,
                                  trajectory_qos())
    try:
        # by name: the probe's own subscription counts too
        peer.wait_for(lambda: 'reference' in _subscribers(peer, '/joint_states'), 60, procs,
                      'the reference node subscribed to joint_states')
        peer.wait_for(lambda: 'reference' in _publishers(peer, '/reference/trajectory'), 60,
                      procs, 'the trajectory reader matched')
        peer.spin(0.5)
        assert not got                   # nothing is published before a state came
        peer.wait_for(lambda: peer.publish_state(DRIVER_POSE) and got, 60, procs,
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


# --- issue 20 item 2's bar, against real processes ---------------------------------------

ACTIVATE = 3                        # lifecycle_msgs/Transition id
STAND = (0.5, -0.8, 0.4)            # where the arm stands when the stack comes up, rad
# The plant has ros2_control's forward-controller semantics (issue 20 item 4): the last
# command is applied for ever, no brake on command loss; before the first effort the drive
# stays braked, as a real drive does until it is enabled, so the arm stands at STAND while
# the controller is inactive.
PLANT_PARAMS = {'clock': 'realtime', 'initial_position': list(STAND),
                'command_semantics': 'forward'}


def _hardware_controller():
    """Return the start settings of the shipped hardware profile's controller."""
    data = yaml.safe_load(config_path('puma560_hardware.yaml').read_text())
    section = data['/**/controller']['ros__parameters']
    return {k: section[k] for k in ('autostart', 'configure_at_start')}


def test_activated_by_hand_the_controller_approaches_from_where_the_arm_stands(
        tmp_path, domain_id, procs, monkeypatch):
    """
    The arm stands at (0.5, -0.8, 0.4) rad; the controller starts inactive; a person activates.

    From the first state the controller answers (its command names that state) to the
    planned time + 1 s, judged by the recorded states' own stamps (a bag: every state,
    not a sample of them): |tau - G(q)| within 25 % of each joint's torque limit (tau: the
    plant's effort, the torque applied over the tick), no joint faster than half its speed
    limit, and at the end every joint within 2 % of its move from the target. Before the
    activation the controller sends nothing.
    """
    from trajectory_msgs.msg import JointTrajectory

    from puma_fuzzy_ctc.bags import read_run
    from puma_fuzzy_ctc.graph.launcher import stop_process
    from puma_fuzzy_ctc.model.dynamics import Puma560
    from puma_fuzzy_ctc.model.limits import TORQUE_LIMITS
    from puma_fuzzy_ctc.nodes.qos import trajectory_qos

    bag = tmp_path / 'bag'
    procs.append(start_node('plant', domain_id, tmp_path, PLANT_PARAMS))
    procs.append(start_node('reference', domain_id, tmp_path,
                            {'approach': True, 'scenario': 'step'}))
    procs.append(start_node('controller', domain_id, tmp_path,
                            {**_hardware_controller(), 'mode': 'lyapunov'}))
    recorder = start_node('recorder', domain_id, tmp_path, {'output': str(bag)})
    procs.append(recorder)
    peer = Probe(domain_id, monkeypatch, plant_states_only=True)
    plans = []
    peer.node.create_subscription(JointTrajectory, 'reference/trajectory', plans.append,
                                  trajectory_qos())
    cmds = peer.commands
    try:
        peer.wait_for(lambda: plans, 120, procs, 'the approach planned from the first state')
        peer.wait_for(lambda: 'recorder' in _subscribers(peer, '/joint_states'), 60, procs,
                      'the recorder subscribed')
        # the hardware profile's start: configured, then nothing until a person activates
        peer.wait_for(lambda: peer.state_of('controller') == 'inactive', 60, procs,
                      'the controller configured itself')
        # a state at this probe before the activation: the pose before the first answer
        peer.wait_for(lambda: peer.states, 60, procs, 'a state at the probe')
        peer.spin(0.5)
        assert not cmds                                    # nothing moves by itself
        assert peer.transition('controller', ACTIVATE)
        peer.wait_for(lambda: cmds, 30, procs, 'a command after the activation')
        t0 = cmds[0].stamp                                 # the state it answered
        assert t0 is not None
        duration = plans[-1].points[-1].time_from_start
        end = t0 + duration.sec * 1_000_000_000 + duration.nanosec + 1_000_000_000
        peer.wait_for(lambda: peer.states and peer.states[-1].stamp >= end + 200_000_000, 60,
                      procs, 'states up to the planned time + 1 s')
        probe_states = list(peer.states)
    finally:
        peer.close()
    stop_process(recorder, grace=10.0, term_wait=3.0)
    run = read_run(bag)
    assert run.reference.times[0] > 0.0                  # the approach, first point after 0
    planned = run.reference.times[-1]
    # "throughout": the states of both readers, the recorder's and this test's probe's,
    # judged together. On a busy host each drops states (under 20 % burst load beside a
    # running suite both lost the same 310 ms once), so the gaps are printed, not bounded;
    # the window's ends must be there, and the start, where a step at activation would
    # ask for 89-100 % of joint 1's limit (test/unit/control/test_approach.py), is
    seen = {int(s): (q, v, e) for s, q, v, e in zip(run.stamp, run.q, run.qd, run.effort)}
    for st in probe_states:
        seen.setdefault(st.stamp, (np.array(st.q), np.array(st.qd), np.array(st.effort)))
    stamps = np.array(sorted(s for s in seen if t0 <= s <= end))
    assert stamps[0] - t0 < 100_000_000 and end - stamps[-1] < 100_000_000
    gap_ms = np.diff(stamps).max() * 1e-6
    window = (run.stamp >= t0) & (run.stamp <= end)
    q, qd, tau = (np.array([seen[s][k] for s in stamps]) for k in range(3))
    arm = Puma560()
    load = np.abs(tau - np.array([arm.gravity(x) for x in q])) / np.array(TORQUE_LIMITS)
    assert load.max() <= 0.25, load.max(axis=0)
    assert np.all(np.abs(qd) <= 0.5 * np.array(VELOCITY_LIMITS)), np.abs(qd).max(axis=0)
    target = _target()
    move = np.abs(target - np.array(STAND))
    assert np.all(np.abs(q[-1] - target) <= 0.02 * move), (q[-1], target)
    # the arm stood where it was put until the controller answered: the last state at or
    # before the one it answered, of either reader (on a busy host the recorder's reader
    # matched the plant's writer only after the activation once, so its bag began after t0)
    before = [s for s in seen if s <= t0]
    assert before, 'neither reader received a state at or before the one answered first'
    assert_allclose(seen[max(before)][0], STAND, atol=1e-3)
    print(f'\napproach after activation: {stamps.size} states ({window.sum()} in the bag, '
          f'largest gap {gap_ms:.0f} ms) '
          f'over {(stamps[-1] - t0) * 1e-9:.3f} s (planned {planned:.3f} s + 1 s); '
          f'max |tau - G| / limit {np.round(load.max(axis=0), 4).tolist()}; '
          f'max |qd| / limit {np.round(np.abs(qd).max(axis=0) / VELOCITY_LIMITS, 4).tolist()}; '
          f'final |q - target| / move {np.round(np.abs(q[-1] - target) / move, 5).tolist()}')
