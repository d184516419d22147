"""
Hostile input at a running controller process (issue 13, items 3 to 6).

Each test starts the real ``controller`` executable in its own ROS domain (201..230), feeds
it good states at about 500 Hz from a test-side node, injects the hostile input of the
issue, and measures from the commands that come back: which good states were answered,
the longest stretch of good states without an answer (in the states' own stamps), and
whether any command was not finite. The bars are the issue's: never a non-finite command;
no control gap over 50 ms from one future-stamped state; at least 80 % of good states
answered while 10000-name states are interleaved; no gap over 100 ms from a 100 000-point
trajectory, and SIGINT still ends the node within a second. ``pytest -s`` prints the
figures that docs/reliability.md quotes.
"""

import itertools
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from puma_fuzzy_ctc.graph.launcher import ros_environment
from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, parse_stamp_tag
from test_faults import _alive, _hold_trajectory, _node_process, _Probe, _stop

_IDS = itertools.count()
_NS = 1_000_000_000
_CONTROLLER = {'mode': 'pd', 'diagnostics_rate_hz': 20.0, 'state_timeout': 0.1}


@pytest.fixture
def domain_id():
    """Return a domain id in 201..230, distinct for each test of this session."""
    return 201 + (os.getpid() * 7 + next(_IDS)) % 30


@pytest.fixture
def controller(tmp_path, domain_id, monkeypatch):
    """Start the node under test, pd with state_timeout 0.1 s, and a probe matched to it."""
    proc = _node_process('controller', domain_id, tmp_path, _CONTROLLER)
    probe = _Probe(domain_id, monkeypatch, name='hostile_probe')
    try:
        probe.traj_pub.publish(_hold_trajectory((0.1, -0.2, 0.3)))
        probe.wait_for(lambda: probe.state_pub.get_subscription_count() >= 1
                       and probe.figure(CONTROLLER_STATUS, 'command_subscribers') != 'nan',
                       60, _alive(proc), 'controller matched')
        yield proc, probe
    finally:
        probe.close()
        _stop(proc)
        assert proc.poll() is not None, 'the controller was left running'


def _good(probe, n, period=0.002):
    """Publish ``n`` good states ``period`` apart; return their stamps."""
    stamps = []
    for _ in range(n):
        s = probe.now_ns()
        probe.state_pub.publish(probe.state(s, (0.0, -0.1, 0.2)))
        stamps.append(s)
        probe.spin(period)
    return stamps


def _answered(probe, stamps):
    tags = {parse_stamp_tag(c[2]) for c in probe.commands}
    return [s for s in stamps if s in tags]


def _gap_ms(stamps, answered):
    """Longest run of good states without an answer, ms of their stamps."""
    pts = sorted(set(answered) | {stamps[0], stamps[-1]})
    return max(b - a for a, b in zip(pts, pts[1:])) / 1e6


def test_nonfinite_output_is_never_sent_and_bad_trajectories_are_refused(controller):
    """Item 3: a velocity of 1e200 and trajectories at 1e308, in degrees or too fast."""
    proc, probe = controller
    alive = _alive(proc)
    _good(probe, 50)
    probe.wait_for(lambda: len(probe.commands) >= 10, 10, alive, 'commands')
    for k in range(50):  # interleaved: a huge velocity, then a good state
        probe.state_pub.publish(probe.state(probe.now_ns(), qd=(1e200, 0.0, 0.0)))
        probe.spin(0.002)
        _good(probe, 1)
    bad_refs = []
    for positions, times in (([[1e308, 0.0, 0.0]], [0.0]),
                             ([[90.0, 90.0, 90.0]], [0.0]),
                             ([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [0.0, 0.1])):
        from puma_fuzzy_ctc.control.reference import Reference
        from puma_fuzzy_ctc.nodes.convert import reference_to_trajectory
        bad_refs.append(reference_to_trajectory(Reference(times, positions),
                                                ('joint_1', 'joint_2', 'joint_3')))
    for msg in bad_refs:
        probe.traj_pub.publish(msg)
        _good(probe, 50)
    probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'rejected_trajectories') == '3',
                   10, alive, 'three trajectories refused')
    fig = probe.diag[CONTROLLER_STATUS]
    values = [x for c in probe.commands for x in c[1]]
    nonfinite = sum(not math.isfinite(x) for x in values)
    print(f'\nitem 3: {len(probe.commands)} commands, {nonfinite} non-finite values; '
          f'rejected_bounds {fig.get("rejected_bounds")}, rejected_trajectories '
          f'{fig["rejected_trajectories"]}, rejected_torques {fig.get("rejected_torques")}')
    assert nonfinite == 0
    assert int(fig['rejected_bounds']) >= 40, fig
    # the commands after the refused trajectories are still computed against the hold at
    # (0.1, -0.2, 0.3): the same state gives the same torque as before them
    first, last = probe.commands[0][1], probe.commands[-1][1]
    assert max(abs(a - b) for a, b in zip(first, last)) < 1e-6, (first, last)


def test_malformed_state_bytes_are_counted_and_the_loop_goes_on(controller):
    """States whose bytes are not a JointState are refused by reason; good ones answered."""
    from rclpy.serialization import serialize_message
    proc, probe = controller
    alive = _alive(proc)
    good = serialize_message(probe.state(probe.now_ns(), (0.0, -0.1, 0.2)))
    for raw in (b'\x00\x01\x00\x00\x01', good[:30], b'\x00\x00\x00\x00' + good[4:]):
        probe.state_pub.publish(raw)     # bytes go out as they are (truncated, big-endian)
        probe.spin(0.005)
    probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'rejected_malformed') not in
                   ('nan', '0'), 10, alive, 'malformed states counted')
    n = len(probe.commands)
    stamps = _good(probe, 20)
    probe.wait_for(lambda: _answered(probe, stamps), 10, alive, 'good states answered')
    assert proc.poll() is None and len(probe.commands) > n
    assert int(probe.figure(CONTROLLER_STATUS, 'rejected_malformed')) >= 1


def test_one_future_stamped_state_leaves_no_control_gap(controller):
    """Item 4: one state stamped 0.4 s ahead, inside max_state_age, between good states."""
    proc, probe = controller
    alive = _alive(proc)
    before = _good(probe, 100)
    probe.state_pub.publish(probe.state(probe.now_ns() + 400_000_000, (0.0, -0.1, 0.2)))
    probe.spin(0.002)
    after = _good(probe, 250)
    probe.wait_for(lambda: _answered(probe, [after[-1]]), 10, alive, 'last state answered')
    probe.spin(0.1)
    stamps = before + after
    answered = _answered(probe, stamps)
    gap = _gap_ms(after, _answered(probe, after))
    print(f'\nitem 4: {len(answered)} of {len(stamps)} good states answered, longest gap '
          f'after the outlier {gap:.1f} ms, rejected_stamp_age '
          f'{probe.figure(CONTROLLER_STATUS, "rejected_stamp_age")}, rejected_stamp_order '
          f'{probe.figure(CONTROLLER_STATUS, "rejected_stamp_order")}')
    assert gap <= 50.0
    assert probe.figure(CONTROLLER_STATUS, 'rejected_stamp_order') == '0'


def test_huge_name_lists_do_not_starve_the_good_states(controller):
    """Item 5: 10000-name states interleaved with good ones; >= 80 % good answered."""
    proc, probe = controller
    alive = _alive(proc)
    names = [f'x{k}' for k in range(9997)] + ['joint_1', 'joint_2', 'joint_3']
    zeros = [0.0] * len(names)
    hostile = probe.state(0, names=names)
    hostile.position, hostile.velocity = zeros, zeros
    _good(probe, 20)
    good = []
    for k in range(300):
        hostile.header.stamp.sec, hostile.header.stamp.nanosec = divmod(probe.now_ns(), _NS)
        probe.state_pub.publish(hostile)
        probe.spin(0.002)
        good += _good(probe, 1)
    probe.wait_for(lambda: _answered(probe, [good[-1]]), 10, alive, 'last state answered')
    probe.spin(0.1)
    share = len(_answered(probe, good)) / len(good)
    print(f'\nitem 5: {share:.1%} of {len(good)} good states answered with 10000-name '
          f'states interleaved; rejected_size '
          f'{probe.figure(CONTROLLER_STATUS, "rejected_size")}')
    assert share >= 0.8
    assert int(probe.figure(CONTROLLER_STATUS, 'rejected_size', '0')) > 0


def test_a_huge_trajectory_does_not_stall_the_loop_and_sigint_ends_it(controller, domain_id):
    """Item 6: a 100 000-point trajectory (6.4 MB) from another process, good states on."""
    proc, probe = controller
    alive = _alive(proc)
    helper = Path(__file__).with_name('_big_trajectory_publisher.py')
    big = subprocess.Popen([sys.executable, str(helper), '100000', '3.0'],
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                           env=ros_environment(domain_id), start_new_session=True, text=True)
    try:
        ready = big.stdout.readline().split()
        assert ready and ready[0] == 'ready', ready
        before = _good(probe, 100)
        big.stdin.write('go\n')
        big.stdin.flush()
        after = _good(probe, 1000)
        probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'rejected_trajectories') == '1',
                       10, alive, 'huge trajectory refused')
        probe.wait_for(lambda: _answered(probe, [after[-1]]), 10, alive, 'last answered')
    finally:
        _stop(big)
    gap = _gap_ms(after, _answered(probe, after))
    stall = max(b - a for a, b in zip(after, after[1:])) / 1e6
    share = len(_answered(probe, before + after)) / len(before + after)
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    try:
        code = proc.wait(timeout=5.0)
    except subprocess.TimeoutExpired:
        code = None
    t_exit = time.monotonic() - t0
    print(f'\nitem 6: {ready[1]} byte trajectory: longest gap {gap:.1f} ms (probe send '
          f'interval max {stall:.1f} ms), {share:.1%} of good states answered; exit code '
          f'{code} {t_exit:.2f} s after SIGINT')
    # the bar is 100 ms of the controller's; a probe that itself sent nothing for longer
    # (CI: 100.6 ms at load) leaves a gap that is not the controller's: 20 ms beyond it
    assert gap <= max(100.0, stall + 20.0), (gap, stall)
    # the bar: the node waits at most 0.5 s in all for acknowledgements, then ends
    # without the interpreter's teardown (nodes/spin.py)
    assert code == 0 and t_exit <= 1.0
