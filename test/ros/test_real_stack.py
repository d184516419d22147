"""
The unchanged controller against a plant with ros2_control's forward-controller semantics.

Issue 20 items 1 and 4: the plant runs ``command_semantics: forward`` (the last command is
applied for ever, no timeout, no brake; best-effort depth-1 command reader; effort state =
applied effort), as a JointGroupEffortController in front of a real arm does. Cases:

- a **state stall** mid-motion and at rest (the plant's ``pause_states`` test hook: it
  keeps integrating but publishes no states): the controller must go stale and command the
  gravity hold G(q) of the last state it used, repeated while stale, and the plant must end
  up applying exactly that hold; then control resumes on the next state. Judged by the
  order of events and by the plant's applied effort, with the nodes' own timestamps (the
  controller's ``stale_hold_after_ms``, printed), never by a wall-clock deadline;
- **shutdown** of the controller (SIGINT; deactivation runs the same code): its final
  hold goes out `HOLD_REPEATS` times;
- a **controller SIGKILL** mid-motion: nothing in our nodes can act, so the plant keeps
  applying the last law torque (asserted exactly) while the arm moves on (printed).

Domain ids: this module's row of `harness.DOMAINS`; discovery on this host; every wait
bounded; every process stopped at teardown (``procs``).
"""

import os
import signal
import time

import numpy as np
import pytest

from puma_fuzzy_ctc.model.dynamics import Puma560
from puma_fuzzy_ctc.model.limits import TORQUE_LIMITS
from puma_fuzzy_ctc.nodes.controller import HOLD_REPEATS
from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, PLANT_STATUS

from harness import alive as _alive, start_node  # noqa: I100 - the test directory's

_NS = 1_000_000_000
CMD = 'effort_controller/commands'
STATE_TIMEOUT = 0.1     # the controller's default


@pytest.fixture
def peer(domain_id, probe_factory):
    """Return the test's probe (plant states only) on this module's domain."""
    p = probe_factory(domain_id, plant_states_only=True)
    p.domain_id = domain_id
    return p


def _wait(peer, what, timeout, procs, message):
    peer.wait_for(what, timeout, _alive(*procs), message)


def _start(peer, tmp_path, procs, *plant_params):
    """Start reference (the step), controller and a forward plant; wait for states."""
    domain = peer.domain_id
    ref = start_node('reference', domain, tmp_path)
    ctrl = start_node('controller', domain, tmp_path, args=('diagnostics_rate_hz:=20.0',))
    plant = start_node('plant', domain, tmp_path, args=(
        'command_semantics:=forward', 'start_min_subscribers:=2',
        'diagnostics_rate_hz:=20.0', *plant_params))
    procs += [ref, ctrl, plant]
    _wait(peer, lambda: len(peer.states) > 50, 90, (ref, ctrl, plant), 'states flowing')
    return ref, ctrl, plant


def _figure(peer, status, key):
    return peer.diag.get(status, {}).get(key)


def _floats(text):
    return np.array([float(x) for x in text.strip('[]()').split(',')])


def _moving(peer):
    """Whether the last two states the peer saw differ by more than 0.1 mrad per ms."""
    if len(peer.states) < 2:
        return False
    (_, s0, q0, _, _), (_, s1, q1, _, _) = peer.states[-2:]
    return s1 > s0 and np.abs(np.subtract(q1, q0)).max() / ((s1 - s0) / 1e6) > 1e-4


def _at_rest(peer):
    """Return whether the step has settled: 3 s of states, the last two < 0.1 mrad/ms apart."""
    return (len(peer.states) > 200 and not _moving(peer)
            and peer.states[-1][1] - peer.states[0][1] > 3 * _NS)


def _ramp_from_here(peer, alive):
    """Give a 3 s ramp of 0.9 rad from the current pose (0.3 rad/s): a long motion."""
    from puma_fuzzy_ctc.control.reference import Reference
    from puma_fuzzy_ctc.nodes.convert import reference_to_trajectory
    _wait(peer, lambda: _at_rest(peer), 60, alive, 'at rest')
    q = np.array(peer.states[-1][2])
    ref = Reference([0.0, 3.0], [q, q + np.array([-0.9, 0.9, -0.9])])
    peer.traj_pub.publish(reference_to_trajectory(ref, ['joint_1', 'joint_2', 'joint_3']))
    _wait(peer, lambda: _moving(peer), 30, alive, 'moving')


def _stall(peer, alive):
    """Pause the plant's states until the controller holds; return what the test judges."""
    n_cmd = len(peer.commands_on[CMD])
    res = peer.set_parameter('plant', 'pause_states', True)
    assert res.successful, res.reason
    holds0 = int(_figure(peer, CONTROLLER_STATUS, 'hold_commands') or 0)
    # stale, and the hold repeated at least twice more (hold_rate_hz, 20 Hz by default)
    _wait(peer, lambda: _figure(peer, CONTROLLER_STATUS, 'state_stale') == 'True'
          and int(_figure(peer, CONTROLLER_STATUS, 'hold_commands')) >= holds0 + 3,
          30, alive, 'the controller holds')
    _wait(peer, lambda: len(peer.commands_on[CMD]) >= n_cmd + 3, 30, alive, 'holds seen')
    applied = peer.diag[PLANT_STATUS]
    _wait(peer, lambda: peer.diag[PLANT_STATUS] is not applied, 10, alive, 'plant status')
    return peer.diag[PLANT_STATUS], peer.diag[CONTROLLER_STATUS], n_cmd


def _judge_stall(peer, plant_fig, ctrl_fig, n_cmd, label):
    """Judge the order of events and the plant's held command (the module docstring)."""
    after = peer.commands_on[CMD][n_cmd:]
    last = after[-1][2]                  # the last good state's stamp: the holds name it
    labels = [c[2] for c in after]
    assert labels == sorted(labels), 'a command named an older state than one before it'
    named = [k for k, c in enumerate(after) if c[2] == last]
    # the first command naming it is the law's answer, then the holds (at rest the two
    # agree to 1e-12 N m, so they are told apart by their place, not their value)
    holds = [after[k] for k in named[1:]]
    assert len(holds) >= 2 and named == list(range(named[0], len(after))), named
    states = [s for s in peer.states if s[1] == last]
    assert states, 'the peer lacks the last good state'
    g = np.clip(Puma560().gravity(np.array(states[0][2])), -np.array(TORQUE_LIMITS),
                TORQUE_LIMITS)
    for h in holds:
        np.testing.assert_allclose(h[1], g, rtol=0, atol=1e-9)
    # the plant ends up applying exactly the hold (forward semantics: no brake, no clamp
    # inside the limits), and it has kept integrating while its states were paused
    np.testing.assert_allclose(_floats(plant_fig['applied_effort']), g, rtol=0, atol=1e-9)
    assert plant_fig['states_paused'] == 'True' and int(plant_fig['holds']) == 0
    delay = float(ctrl_fig['stale_hold_after_ms'])
    assert delay >= STATE_TIMEOUT * 1e3   # never before state_timeout
    print(f'\nstall {label}: the controller\'s first hold {delay:.1f} ms after the last '
          f'good state (state_timeout {STATE_TIMEOUT * 1e3:.0f} ms; bar +10 ms), '
          f'{len(holds)} holds seen, G(q) = {g.round(3).tolist()} N m, the plant '
          f'applies {_floats(plant_fig["applied_effort"]).round(3).tolist()} N m')


def _resume(peer, alive):
    recoveries = int(_figure(peer, CONTROLLER_STATUS, 'recoveries'))
    res = peer.set_parameter('plant', 'pause_states', False)
    assert res.successful, res.reason
    n_states = len(peer.states)
    _wait(peer, lambda: len(peer.states) > n_states + 20, 30, alive, 'states again')
    _wait(peer, lambda: int(_figure(peer, CONTROLLER_STATUS, 'recoveries'))
          == recoveries + 1, 30, alive, 'control resumes')
    first = peer.states[n_states][1]
    assert any(c[2] is not None and c[2] >= first for c in peer.commands_on[CMD]), \
        'no law command answers a state after the stall'


@pytest.mark.parametrize('when', ['mid-motion', 'at rest'])
def test_state_stall_the_controller_holds_and_the_forward_plant_applies_the_hold(
        tmp_path, procs, peer, when):
    """Pause the states mid-motion or at rest: the plant ends up holding G(q_last)."""
    alive = _start(peer, tmp_path, procs)
    if when == 'mid-motion':
        _ramp_from_here(peer, alive)
    else:   # the step settles within about 1.5 s
        _wait(peer, lambda: _at_rest(peer), 60, alive, 'at rest')
    plant_fig, ctrl_fig, n_cmd = _stall(peer, alive)
    _judge_stall(peer, plant_fig, ctrl_fig, n_cmd, when)
    _resume(peer, alive)


def test_controller_shutdown_sends_its_hold_several_times(tmp_path, procs, peer):
    """
    SIGINT (shutdown, which deactivates an active node): `HOLD_REPEATS` holds, then nothing.

    The lifecycle ``deactivate`` runs the same code (``on_shutdown`` calls it).
    """
    ref, ctrl, plant = _start(peer, tmp_path, procs)
    alive = (ref, ctrl, plant)
    _wait(peer, lambda: len(peer.commands_on[CMD]) > 100, 30, alive, 'commands')
    os.killpg(ctrl.pid, signal.SIGINT)
    assert ctrl.wait(timeout=20) == 0
    peer.spin(1.0)
    cmds = peer.commands_on[CMD]
    g_last = np.array(cmds[-1][1])
    # the holds: the commands after the law's answer to the last state (which names the
    # same state and, at rest, agrees with G(q) to 1e-12 N m; told apart by place)
    named = [c for c in cmds if c[2] == cmds[-1][2]]
    tail = named[1:]
    # best effort, depth 1 at the plant, reliable depth 10 at this peer: all arrive here
    assert len(tail) == HOLD_REPEATS, len(tail)
    assert all(c[1] == tail[0][1] for c in tail)
    _wait(peer, lambda: PLANT_STATUS in peer.diag, 10, (plant,), 'plant status')
    np.testing.assert_allclose(_floats(peer.diag[PLANT_STATUS]['applied_effort']), g_last,
                               rtol=0, atol=1e-9)
    log = (tmp_path / 'controller.log').read_text()
    assert log.count('gravity hold G(q) of the last good state') == 1   # logged once


def test_controller_sigkill_leaves_the_last_law_torque_applied(tmp_path, procs, peer):
    """
    SIGKILL mid-motion: the forward plant applies the last law torque for ever.

    What a real arm behind a JointGroupEffortController does: no node of ours is left to
    act; docs/reliability.md names the drive's and the stack's features that must.
    """
    ref, ctrl, plant = _start(peer, tmp_path, procs)
    _ramp_from_here(peer, (ref, ctrl, plant))
    os.killpg(ctrl.pid, signal.SIGKILL)
    t_kill = time.monotonic()
    ctrl.wait(timeout=5)
    peer.spin(0.2)                       # commands in flight land
    n = len(peer.states)
    _wait(peer, lambda: len(peer.states) > n + 200, 30, (plant,), 'states after the kill')
    after = peer.states[n:]
    effort = np.array([s.effort for s in after])
    # one law torque held for good; not necessarily the probe's last: the plant and the
    # probe are two readers, and the last samples of a killed writer can reach one only
    last = effort[0]
    np.testing.assert_array_equal(effort, np.broadcast_to(last, effort.shape))
    sent = [np.array(c[1]) for c in peer.commands_on[CMD]]
    assert any(np.array_equal(last, c) for c in sent[-100:]), (last, sent[-1])
    q = np.array([s[2] for s in after])
    span = (after[-1][1] - after[0][1]) / _NS
    print(f'\ncontroller SIGKILL: the plant applied the last law torque '
          f'{last.round(3).tolist()} N m on every one of {len(after)} states over {span:.2f} s '
          f'after the kill ({time.monotonic() - t_kill:.2f} s of wall time); the arm moved '
          f'{np.abs(q[-1] - q[0]).round(3).tolist()} rad meanwhile, ending at '
          f'{q[-1].round(3).tolist()} rad')
