"""
The controller and the plant as managed nodes, driven over the standard lifecycle services.

A test-side node stands in for the other side of the loop (states for the controller,
commands for the plant) and calls ``~/change_state`` / ``~/get_state`` as ``ros2 lifecycle``
would. Domain ids from test/ros/harness.py's table; every wait is
bounded and every process is stopped at the end.
"""

import os
import time

import numpy as np
import pytest

from puma_fuzzy_ctc.model.dynamics import Puma560

from harness import Probe, Q, start_node

# lifecycle_msgs/Transition ids
CONFIGURE, CLEANUP, ACTIVATE, DEACTIVATE = 1, 2, 3, 4


def test_controller_deactivates_and_resumes_over_the_lifecycle_services(
        tmp_path, domain_id, procs, monkeypatch):
    """
    Deactivate: no command while states keep coming; activate: the next state is answered.

    Deactivation itself sends its final command, the gravity hold of the last state (5 times).
    """
    procs.append(start_node('controller', domain_id, tmp_path, args=('mode:=pd',)))  # autostart
    peer = Probe(domain_id, monkeypatch, plant_states_only=True)
    cmds = peer.commands_on['effort_controller/commands']
    try:
        assert peer.state_of('controller') == 'active'
        peer.publish_trajectory()
        peer.wait_for(lambda: peer.state_pub.get_subscription_count() >= 1
                      and peer.traj_pub.get_subscription_count() >= 1, 30, procs, 'matched')
        peer.spin(0.3)
        stamps = []
        peer.wait_for(lambda: stamps.append(peer.publish_state()) or len(cmds) >= 20, 30,
                      procs, 'commands while active')
        assert {tag for _, _, tag in cmds} <= set(stamps)

        assert peer.transition('controller', DEACTIVATE)
        assert peer.state_of('controller') == 'inactive'
        inactive = []
        for _ in range(100):                     # 0.5 s of states: none is answered
            inactive.append(peer.publish_state())
            peer.spin(0.005)
        peer.spin(0.3)
        # nothing answers a state sent while inactive (answers to earlier states still in
        # flight on a busy host may come in late, and they name those earlier states)
        assert not {tag for _, _, tag in cmds} & set(inactive)
        # the last command, sent at deactivation (5 times): G(q) of the last state, naming it
        _, hold, tag = cmds[-1]
        np.testing.assert_allclose(hold, Puma560().gravity(Q), rtol=1e-9, atol=1e-9)
        assert tag in stamps

        assert peer.transition('controller', ACTIVATE)
        stamp = peer.publish_state()
        peer.wait_for(lambda: any(t == stamp for _, _, t in cmds), 30, procs,
                      'the first state after activate answered')
    finally:
        peer.close()


def test_cleanup_and_configure_reread_read_only_parameters(tmp_path, domain_id, procs,
                                                           monkeypatch):
    """``effort_controller`` is fixed while configured and re-read by configure."""
    procs.append(start_node('controller', domain_id, tmp_path, args=('mode:=pd',)))
    peer = Probe(domain_id, monkeypatch, plant_states_only=True,
                 command_topics=('effort_controller/commands',
                                 'forward_effort_controller/commands'))
    try:
        assert peer.state_of('controller') == 'active'
        refused = peer.set_parameter('controller', 'effort_controller',
                                     'forward_effort_controller')
        assert not refused.successful and 'configure' in refused.reason
        assert peer.transition('controller', DEACTIVATE)
        assert peer.transition('controller', CLEANUP)
        assert peer.state_of('controller') == 'unconfigured'
        # no command topic while unconfigured (the graph may take a moment to show it)
        peer.wait_for(lambda: 'controller' not in {
            i.node_name for i in peer.node.get_publishers_info_by_topic(
                '/effort_controller/commands')}, 30, procs, 'the command publisher gone')
        ok = peer.set_parameter('controller', 'effort_controller', 'forward_effort_controller')
        assert ok.successful, ok.reason
        assert peer.transition('controller', CONFIGURE)
        assert peer.transition('controller', ACTIVATE)
        peer.publish_trajectory()
        new = peer.commands_on['forward_effort_controller/commands']
        peer.wait_for(lambda: peer.publish_state() and len(new) >= 5, 30, procs,
                      'commands on the renamed controller topic')
        assert not peer.commands_on['effort_controller/commands']
        # an unavailable transition is refused, and the node lives on
        assert not peer.transition('controller', CONFIGURE)
        assert peer.state_of('controller') == 'active'
        from lifecycle_msgs.srv import GetAvailableStates, GetAvailableTransitions
        labels = {t.transition.label for t in peer.call(
            GetAvailableTransitions, '/controller/get_available_transitions',
            GetAvailableTransitions.Request(), resend=5.0).available_transitions}
        assert 'deactivate' in labels and 'configure' not in labels
        states = {st.label for st in peer.call(
            GetAvailableStates, '/controller/get_available_states',
            GetAvailableStates.Request(), resend=5.0).available_states}
        assert {'unconfigured', 'inactive', 'active', 'finalized'} <= states
    finally:
        peer.close()


def test_plant_stops_and_resumes_stepping_and_holds_when_the_controller_deactivates(
        tmp_path, domain_id, procs, monkeypatch):
    """
    Controller deactivated: the plant's safe reaction takes over; plant deactivated: no states.

    The plant (realtime, autostart) activates once the controller and this test subscribe;
    after its own deactivation no state comes, and after activate states resume from the
    pose it stopped at.
    """
    procs.append(start_node('reference', domain_id, tmp_path, args=('scenario:=step',)))
    procs.append(start_node('controller', domain_id, tmp_path, args=('mode:=pd',
                            'diagnostics_rate_hz:=20.0')))
    procs.append(start_node('plant', domain_id, tmp_path, args=('start_min_subscribers:=2',
                            'diagnostics_rate_hz:=20.0')))
    peer = Probe(domain_id, monkeypatch, plant_states_only=True)
    try:
        peer.wait_for(lambda: len(peer.states) > 300, 60, procs, 'the loop running')
        assert peer.state_of('plant') == 'active'

        assert peer.transition('controller', DEACTIVATE)
        # no command for command_timeout (20 ms): the drive's safe reaction holds the arm
        peer.wait_for(lambda: int(peer.diag.get('plant: timing', {}).get('hold_onsets', 0))
                      >= 1, 30, procs, 'the plant holding after the controller stopped')
        n = len(peer.states)
        peer.spin(0.2)
        assert len(peer.states) > n             # the plant steps on, holding

        assert peer.transition('plant', DEACTIVATE)
        assert peer.state_of('plant') == 'inactive'
        t_inactive = time.time_ns()       # the plant stamps with this host's system clock
        peer.spin(0.8)
        # inactive: no stepping, no states stamped after it answered (states stepped
        # before may still arrive late on a busy host)
        assert all(s.stamp < t_inactive for s in peer.states)
        n = len(peer.states)
        last_stamp, last_q = max((s.stamp, s.q) for s in peer.states)

        assert peer.transition('plant', ACTIVATE)
        peer.wait_for(lambda: len(peer.states) > n + 50, 30, procs, 'states after activate')
        stamp, q = min((s.stamp, s.q) for s in peer.states[n:])
        assert stamp > last_stamp
        # resumed from the pose it stopped at (one 1 ms step of the hold away)
        np.testing.assert_allclose(q, last_q, atol=1e-3)
    finally:
        peer.close()


def test_plant_tick_takes_the_newest_command_and_drops_one_sent_before_activation(
        tmp_path, domain_id, procs, monkeypatch):
    """
    Realtime: the tick takes the command from its reader (no executor callback) and applies it.

    A command published while the plant is only configured waits in the reader; the first
    tick after ``activate`` finds it older than the activation and drops it (the safe
    reaction holds, ``inactive_commands`` counts it). Commands answering the states are
    then applied as sent (each state's ``effort`` is one of them) and their round trip and
    fresh steps are counted.
    """
    procs.append(start_node('plant', domain_id, tmp_path, args=('autostart:=false',
                            'diagnostics_rate_hz:=20.0', 'command_timeout:=1.0')))
    peer = Probe(domain_id, monkeypatch, plant_states_only=True)
    before, answer = (5.0, -7.0, 3.0), (2.0, 30.0, 4.0)   # within the torque limits
    try:
        assert peer.transition('plant', CONFIGURE)
        peer.wait_for(lambda: peer.cmd_pub.get_subscription_count() >= 1, 30, procs,
                      'the plant subscribed to the commands')
        peer.publish_command(before)
        # received long before the activation (a busy host delays delivery by far less),
        # and within command_timeout (1 s) of it, so only the activation rule can drop it
        peer.spin(0.8)
        assert peer.transition('plant', ACTIVATE)
        peer.wait_for(lambda: len(peer.states) > 20, 30, procs, 'states after activate')
        first = [s.effort for s in peer.states[:20]]
        assert all(not np.allclose(e, before) for e in first), 'the old command was applied'

        def answer_and_check():
            # answer the newest state, every 2 ms, until an answer was applied and one
            # step counted fresh (how many it takes is the host's)
            peer.publish_command(answer, tag=peer.states[-1].stamp)
            peer.spin(0.002)
            return (any(np.allclose(s.effort, answer) for s in peer.states[-200:])
                    and int(peer.diag.get('plant: timing', {}).get('fresh', 0)) >= 1)
        peer.wait_for(answer_and_check, 60, procs, 'an answer applied and a fresh step')
        diag = peer.diag['plant: timing']
        assert int(diag['inactive_commands']) >= 1
        assert float(diag['rtt_p50_ms']) > 0.0
    finally:
        peer.close()


def test_configured_plant_publishes_the_urdf_latched(tmp_path, domain_id, procs, monkeypatch):
    """``robot_description`` (std_msgs/String, reliable, transient local) from configure on."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
    from std_msgs.msg import String

    from puma_fuzzy_ctc.nodes.qos import latched_qos
    from puma_fuzzy_ctc.resources import urdf_path

    procs.append(start_node('plant', domain_id, tmp_path, args=('start_min_subscribers:=5',)))
    peer = Probe(domain_id, monkeypatch, plant_states_only=True)
    got = []
    try:
        # subscribed late, after the plant published it: transient local delivers it
        peer.wait_for(lambda: peer.node.get_publishers_info_by_topic('/robot_description'),
                      30, procs, 'the robot_description publisher')
        peer.spin(0.5)
        peer.node.create_subscription(String, 'robot_description',
                                      lambda m: got.append(m.data), latched_qos())
        peer.wait_for(lambda: got, 30, procs, 'the URDF')
        assert got == [urdf_path().read_text()]
        assert peer.state_of('plant') == 'inactive'   # configured, waiting for 5 readers
        (info,) = peer.node.get_publishers_info_by_topic('/robot_description')
        assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
        assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    finally:
        peer.close()


def test_joint_offsets_and_signs_map_states_in_and_torques_out(tmp_path, domain_id, procs,
                                                               monkeypatch):
    """
    Driver angles q_driver = sign * q_model + offset are mapped before the law and back after.

    The deactivation's gravity hold shows both ends: it is G of the *model* pose, with the
    driver's signs.
    """
    offsets, signs = (0.3, 0.2, -0.1), (-1.0, 1.0, -1.0)
    procs.append(start_node('controller', domain_id, tmp_path, args=('mode:=pd',
                            f'joint_offsets:={list(offsets)}', f'joint_signs:={list(signs)}')))
    peer = Probe(domain_id, monkeypatch, plant_states_only=True)
    cmds = peer.commands_on['effort_controller/commands']
    q_driver = tuple(s * q + o for s, q, o in zip(signs, Q, offsets))
    try:
        peer.publish_trajectory()                       # in the model's angles: Q
        peer.wait_for(lambda: peer.state_pub.get_subscription_count() >= 1
                      and peer.traj_pub.get_subscription_count() >= 1, 30, procs, 'matched')
        peer.spin(0.3)
        peer.wait_for(lambda: peer.publish_state(q_driver) and len(cmds) >= 10, 30, procs,
                      'commands')
        assert peer.transition('controller', DEACTIVATE)
        peer.spin(0.3)
        np.testing.assert_allclose(cmds[-1][1], np.array(signs) * Puma560().gravity(Q),
                                   rtol=1e-9, atol=1e-9)
    finally:
        peer.close()


def test_a_refused_autostart_configure_is_one_line_and_exit_code_2(tmp_path, domain_id):
    """A bad read-at-configure value (the model file) fails the start like a bad -p value."""
    import subprocess

    from puma_fuzzy_ctc.graph.launcher import executable_command, ros_environment
    res = subprocess.run(executable_command('controller') + [
        '--ros-args', '-p', 'model:=/nonexistent/params.yaml', '-p', 'thread_priority:=0'],
        env=ros_environment(domain_id), capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = [ln for ln in (res.stdout + res.stderr).splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith('controller: error: '), lines
    assert '/nonexistent/params.yaml' in lines[0]


def _shm_segments(pid):
    """Return the Fast DDS shared-memory segments process ``pid`` maps (its participant's)."""
    import re
    with open(f'/proc/{pid}/maps') as f:
        return set(re.findall(r'/dev/shm/(fastrtps_[0-9a-f]{16})$', f.read(), re.M))


@pytest.mark.parametrize('name', ['plant', 'controller', 'reference'])
def test_a_node_stopped_by_sigint_leaves_no_shared_memory_behind(
        tmp_path, domain_id, procs, name):
    """
    SIGINT ends the process without the interpreter's teardown (``os._exit``, nodes/spin.py).

    Before it, the node, the lifecycle state machine, the handles no executor tracks (the
    plant's polled command reader) and the context are destroyed, so the DDS participant
    goes and removes its segment in /dev/shm; each segment left behind is 0.5 MB of memory
    until the machine restarts (1400 of them had piled up here in a day of test runs).
    """
    import signal
    proc = start_node(name, domain_id, tmp_path)
    procs.append(proc)
    mine, deadline = set(), time.monotonic() + 30
    while not mine and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
        mine = _shm_segments(proc.pid)
    assert mine, f'{name} mapped no Fast DDS segment within 30 s'
    time.sleep(1.0)   # configured (the managed nodes' autostart), then stopped
    proc.send_signal(signal.SIGINT)
    assert proc.wait(10) == 0
    left = [s for s in mine if os.path.exists(f'/dev/shm/{s}')]
    assert not left, f'{name} left {left} in /dev/shm'
