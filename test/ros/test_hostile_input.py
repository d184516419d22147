"""
Hostile input at a running controller process (issue 13, items 3 to 6).

Each test starts the real ``controller`` executable in its own ROS domain (test/ros/
harness.py's table), feeds it good states at about 500 Hz from a test-side node, injects the
hostile input of the issue, and measures from the commands that come back: which good states
were answered, the longest stretch of good states without an answer (in the states' own
stamps), and whether any command was not finite. Issue 13's bars were absolute (a gap of
50 ms, 80 % answered, 100 ms, a second to exit); a busy host misses those without any fault
of the node (issue 25), so each is judged here as a property or against a floor measured in
the same test: never a non-finite command; a future-stamped state makes no good state
rejected; with 10000-name states interleaved at least 80 % of the share answered with cheap
bad states interleaved the same way; a 100 000-point trajectory adds at most 100 ms to the
longest gap of the same run before it; SIGINT ends the node with code 0. ``pytest -s``
prints the figures that docs/reliability.md quotes.
"""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from puma_fuzzy_ctc.graph.launcher import ros_environment
from puma_fuzzy_ctc.graph.launcher import stop_process
from puma_fuzzy_ctc.wire import CONTROLLER_STATUS

from harness import NS, Probe, alive, hold_trajectory, start_node

_NS = NS
_CONTROLLER = {'mode': 'pd', 'diagnostics_rate_hz': 20.0, 'state_timeout': 0.1}


def _stop(proc):
    stop_process(proc, grace=3.0, term_wait=3.0)


@pytest.fixture
def controller(tmp_path, domain_id, monkeypatch):
    """Start the node under test, pd with state_timeout 0.1 s, and a probe matched to it."""
    proc = start_node('controller', domain_id, tmp_path, _CONTROLLER)
    probe = Probe(domain_id, monkeypatch, name='hostile_probe')
    try:
        probe.traj_pub.publish(hold_trajectory((0.1, -0.2, 0.3)))
        probe.wait_for(lambda: probe.state_pub.get_subscription_count() >= 1
                       and probe.figure(CONTROLLER_STATUS, 'command_subscribers') != 'nan',
                       60, alive(proc), 'controller matched')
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
    tags = {c.stamp for c in probe.commands}
    return [s for s in stamps if s in tags]


def _gap_ms(stamps, answered):
    """Longest run of good states without an answer, ms of their stamps."""
    pts = sorted(set(answered) | {stamps[0], stamps[-1]})
    return max(b - a for a, b in zip(pts, pts[1:])) / 1e6


def test_nonfinite_output_is_never_sent_and_bad_trajectories_are_refused(controller):
    """Item 3: a velocity of 1e200 and trajectories at 1e308, in degrees or too fast."""
    proc, probe = controller
    running = alive(proc)
    _good(probe, 50)
    probe.wait_for(lambda: len(probe.commands) >= 10, 30, running, 'commands')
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
                   30, running, 'three trajectories refused')
    fig = probe.diag[CONTROLLER_STATUS]
    values = [x for c in probe.commands for x in c[1]]
    nonfinite = sum(not math.isfinite(x) for x in values)
    print(f'\nitem 3: {len(probe.commands)} commands, {nonfinite} non-finite values; '
          f'rejected_bounds {fig.get("rejected_bounds")}, rejected_trajectories '
          f'{fig["rejected_trajectories"]}, rejected_torques {fig.get("rejected_torques")}')
    assert nonfinite == 0
    # a good state published right behind a bad one may replace it in the depth-1 queue
    # before the node takes it (how often is the host's): seen, and never over-counted
    assert 1 <= int(fig['rejected_bounds']) <= 50, fig
    # the commands after the refused trajectories are still computed against the hold at
    # (0.1, -0.2, 0.3): the same state gives the same torque as before them
    first, last = probe.commands[0][1], probe.commands[-1][1]
    assert max(abs(a - b) for a, b in zip(first, last)) < 1e-6, (first, last)


def test_malformed_state_bytes_are_counted_and_the_loop_goes_on(controller):
    """States whose bytes are not a JointState are refused by reason; good ones answered."""
    from rclpy.serialization import serialize_message
    proc, probe = controller
    running = alive(proc)
    good = serialize_message(probe.state(probe.now_ns(), (0.0, -0.1, 0.2)))
    for raw in (b'\x00\x01\x00\x00\x01', good[:30], b'\x00\x00\x00\x00' + good[4:]):
        probe.state_pub.publish(raw)     # bytes go out as they are (truncated, big-endian)
        probe.spin(0.005)
    probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'rejected_malformed') not in
                   ('nan', '0'), 30, running, 'malformed states counted')
    n = len(probe.commands)
    stamps = _good(probe, 20)
    probe.wait_for(lambda: _answered(probe, stamps), 30, running, 'good states answered')
    assert proc.poll() is None and len(probe.commands) > n
    assert int(probe.figure(CONTROLLER_STATUS, 'rejected_malformed')) >= 1


def test_one_future_stamped_state_leaves_no_control_gap(controller):
    """Item 4: one state stamped 0.4 s ahead, inside max_state_age, between good states."""
    proc, probe = controller
    running = alive(proc)
    before = _good(probe, 100)
    probe.state_pub.publish(probe.state(probe.now_ns() + 400_000_000, (0.0, -0.1, 0.2)))
    probe.spin(0.002)
    after = _good(probe, 250)
    probe.wait_for(lambda: _answered(probe, [after[-1]]), 30, running, 'last state answered')
    probe.spin(0.1)
    stamps = before + after
    answered = _answered(probe, stamps)
    gap = _gap_ms(after, _answered(probe, after))
    print(f'\nitem 4: {len(answered)} of {len(stamps)} good states answered, longest gap '
          f'after the outlier {gap:.1f} ms, rejected_stamp_age '
          f'{probe.figure(CONTROLLER_STATUS, "rejected_stamp_age")}, rejected_stamp_order '
          f'{probe.figure(CONTROLLER_STATUS, "rejected_stamp_order")}')
    # the defect this guards against: the outlier taken as the newest stamp, and the good
    # states after it refused as out of order for 0.4 s; none is refused, and the last one
    # is answered (the gap itself is the host's, printed)
    assert probe.figure(CONTROLLER_STATUS, 'rejected_stamp_order') == '0'
    assert probe.figure(CONTROLLER_STATUS, 'rejected_stamp_age') in ('0', '1')
    assert _answered(probe, [after[-1]])


def _interleaved(probe, hostile, n=300):
    """Publish ``hostile`` then one good state, ``n`` times; return the good stamps."""
    good = []
    for _ in range(n):
        hostile.header.stamp.sec, hostile.header.stamp.nanosec = divmod(probe.now_ns(), _NS)
        probe.state_pub.publish(hostile)
        probe.spin(0.002)
        good += _good(probe, 1)
    return good


def test_huge_name_lists_do_not_starve_the_good_states(controller):
    """
    Item 5: 10000-name states interleaved with good ones cost little more than cheap ones.

    The floor is measured in the same test: the same pattern with a cheap bad state (wrong
    joint names, three of them) in place of the huge one. A good state published right
    behind a bad one can replace it in the node's depth-1 queue, and how often that happens
    is the host's; what the huge lists may not do is take the node so long that it misses
    many more: at least 80 % of the floor's share answered.
    """
    proc, probe = controller
    running = alive(proc)
    names = [f'x{k}' for k in range(9997)] + ['joint_1', 'joint_2', 'joint_3']
    zeros = [0.0] * len(names)
    hostile = probe.state(0, names=names)
    hostile.position, hostile.velocity = zeros, zeros
    cheap = probe.state(0, names=('a', 'b', 'c'))
    _good(probe, 20)
    floor_good = _interleaved(probe, cheap)
    probe.wait_for(lambda: _answered(probe, [floor_good[-1]]), 30, running,
                   'last state answered')
    good = _interleaved(probe, hostile)
    probe.wait_for(lambda: _answered(probe, [good[-1]]), 30, running, 'last state answered')
    probe.spin(0.1)
    floor = len(_answered(probe, floor_good)) / len(floor_good)
    share = len(_answered(probe, good)) / len(good)
    print(f'\nitem 5: {share:.1%} of {len(good)} good states answered with 10000-name '
          f'states interleaved, {floor:.1%} with cheap bad states interleaved; rejected_size '
          f'{probe.figure(CONTROLLER_STATUS, "rejected_size")}')
    assert share >= 0.8 * floor, (share, floor)
    assert int(probe.figure(CONTROLLER_STATUS, 'rejected_size', '0')) > 0


def test_a_huge_trajectory_does_not_stall_the_loop_and_sigint_ends_it(controller, domain_id):
    """Item 6: a 100 000-point trajectory (6.4 MB) from another process, good states on."""
    proc, probe = controller
    running = alive(proc)
    helper = Path(__file__).with_name('_big_trajectory_publisher.py')
    big = subprocess.Popen([sys.executable, str(helper), '100000', '3.0'],
                           stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                           env=ros_environment(domain_id), start_new_session=True, text=True)
    try:
        ready = big.stdout.readline().split()
        assert ready and ready[0] == 'ready', ready
        before = _good(probe, 1000)
        big.stdin.write('go\n')
        big.stdin.flush()
        after = _good(probe, 1000)
        probe.wait_for(lambda: probe.figure(CONTROLLER_STATUS, 'rejected_trajectories') == '1',
                       30, running, 'huge trajectory refused')
        probe.wait_for(lambda: _answered(probe, [after[-1]]), 30, running, 'last answered')
    finally:
        _stop(big)
    gap = _gap_ms(after, _answered(probe, after))
    floor = _gap_ms(before, _answered(probe, before))
    stall = max(b - a for a, b in zip(after, after[1:])) / 1e6
    share = len(_answered(probe, before + after)) / len(before + after)
    os.killpg(proc.pid, signal.SIGINT)
    t0 = time.monotonic()
    try:
        code = proc.wait(timeout=30.0)
    except subprocess.TimeoutExpired:
        code = None
    t_exit = time.monotonic() - t0
    print(f'\nitem 6: {ready[1]} byte trajectory: longest gap {gap:.1f} ms (before it, '
          f'same run: {floor:.1f} ms; probe send interval max {stall:.1f} ms), {share:.1%} '
          f'of good states answered; exit code {code} {t_exit:.2f} s after SIGINT')
    # issue 13's bar is 100 ms of the controller's own; judged against the longest gap of
    # the 1000 states before the trajectory came (the same host, the same minute), and
    # against a probe that itself sent nothing for longer (CI: 100.6 ms at load)
    assert gap <= max(floor, stall) + 100.0, (gap, floor, stall)
    # the node waits at most 0.5 s in all for acknowledgements, then ends without the
    # interpreter's teardown (nodes/spin.py): it ends, cleanly; how fast is the host's
    assert code == 0
