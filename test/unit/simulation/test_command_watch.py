"""
The plant's command watch (simulation/command_watch.py), in process, without ROS.

Each case is a situation the plant node meets around its tick; the expected decision is
derived by hand from the rules the module states (a step of 1 ms, the deadline of step k+1
at t0 + (k + 1) ms, a command fresh while at most ``timeout`` old).
"""

import math

import pytest

from puma_fuzzy_ctc.simulation.command_watch import (
    COUNTS, MAX_CATCH_UP, CommandWatch, finite_command)

MS = 1_000_000
DT = MS
TIMEOUT = 20 * MS
T0 = 10_000 * MS          # ROS time of step 0 (the stamps' clock)
M0 = 500 * MS             # monotonic time of step 0 (the deadlines' clock)
TAU = (1.0, -2.0, 3.0)


def _watch(held=False):
    w = CommandWatch(DT, TIMEOUT, held)
    w.reset(0)
    return w


@pytest.mark.parametrize('data, ok', [
    ((1.0, 2.0, 3.0), True),
    ([0.0, -0.0, 1e300], True),
    ((1.0, 2.0), False),
    ((1.0, 2.0, 3.0, 4.0), False),
    ((float('nan'), 0.0, 0.0), False),
    ((0.0, float('inf'), 0.0), False),
    ((0.0, 0.0, -float('inf')), False),
    (None, False),
    ((), False),
])
def test_a_command_is_three_finite_numbers(data, ok):
    w = _watch()
    assert finite_command(data) is ok
    assert w.offer(data, None, 5) is ok
    assert w.n['bad_commands'] == (0 if ok else 1)
    assert (w.command is not None) is ok


def test_a_bad_command_leaves_the_last_good_one():
    w = _watch()
    w.offer(TAU, 7, 100)
    w.offer((math.nan, 0.0, 0.0), 8, 200)
    assert w.command == (TAU, 7, 100)


def test_commands_sent_before_activation_are_never_applied():
    w = _watch()
    w.reset(1000)
    assert not w.offer(TAU, None, 999)
    assert w.n['inactive_commands'] == 1 and w.command is None
    assert w.offer(TAU, None, 1000)
    # a bad one from before activation counts as inactive, not bad: it is never looked at
    assert not w.offer((math.nan,), None, 10)
    assert w.n['inactive_commands'] == 2 and w.n['bad_commands'] == 0


@pytest.mark.parametrize('behind, expected', [
    (-1, None),                 # before step 1's deadline: nothing due
    (0, 1), (DT // 2, 1),       # at the deadline, or under half a step after: one step
    (DT - 1, 1), (DT, 2),       # the next deadline passed: two steps
    (7 * DT + 3, 8),
    (10_000 * DT, MAX_CATCH_UP),  # a very late tick catches up at most 50 steps
])
def test_steps_due_at_a_tick(behind, expected):
    w = _watch()
    w.offer(TAU, T0, T0)
    plan = w.plan(M0 + DT + behind, T0 + 1, 0, (M0, T0), T0)
    assert (plan[0] if plan else None) == expected


@pytest.mark.parametrize('behind, late', [(0, False), (DT // 2, False), (DT // 2 + 1, True),
                                          (3 * DT, True)])
def test_a_late_tick_is_an_overrun_and_none_of_its_steps_is_fresh(behind, late):
    """More than half a step after its deadline."""
    w = _watch()
    w.offer(TAU, T0, T0)       # the command of the last state, here at once
    steps, tau, _ = w.plan(M0 + DT + behind, T0 + 1, 0, (M0, T0), T0)
    assert tau == TAU
    assert w.n['overruns'] == int(late)
    assert w.n['late_steps'] == (steps if late else 0)
    assert w.n['fresh'] == int(not late)
    assert w.n['stale_cycles'] == (steps if late else steps - 1)


@pytest.mark.parametrize('age, applied', [(0, True), (TIMEOUT, True), (TIMEOUT + 1, False)])
def test_a_command_is_applied_while_at_most_timeout_old(age, applied):
    w = _watch()
    w.offer(TAU, T0, T0)
    steps, tau, got_age = w.plan(M0 + DT, T0 + age, 0, (M0, T0), T0)
    assert steps == 1
    assert (tau == TAU) if applied else (tau is None)
    assert got_age == (age if applied else None)
    assert w.n['holds'] == (0 if applied else 1)
    assert w.n['hold_onsets'] == (0 if applied else 1)


def test_hold_onset_is_counted_once_with_the_age_of_the_last_command():
    w = _watch()
    w.offer(TAU, T0, T0)
    for k in range(5):   # five ticks, every one past the timeout: one onset, five holds
        w.plan(M0 + (k + 1) * DT, T0 + TIMEOUT + 3 * MS + k * MS, k, (M0, T0), None)
    assert w.n['hold_onsets'] == 1 and w.n['holds'] == 5
    assert w.n['hold_onset_age_ms'] == pytest.approx(23.0)
    w.offer(TAU, None, T0 + 30 * MS)   # a new command ends the hold; the next loss counts
    w.plan(M0 + 6 * DT, T0 + 30 * MS, 5, (M0, T0), None)
    w.plan(M0 + 7 * DT, T0 + 60 * MS, 6, (M0, T0), None)
    assert w.n['hold_onsets'] == 2


def test_no_command_yet_is_a_hold_without_an_onset():
    """The onset is the watchdog's reaction to commands that stopped; none came yet."""
    w = _watch()
    steps, tau, age = w.plan(M0 + DT, T0, 0, (M0, T0), T0)
    assert (steps, tau, age) == (1, None, None)
    assert w.n['holds'] == 1 and w.n['hold_onsets'] == 0


@pytest.mark.parametrize('tag, arrival, fresh, by_deadline', [
    (T0, T0 + DT, True, True),          # names the last state, arrived by the step's end
    (T0, T0 + DT + 1, True, False),     # names it, arrived after the step's end
    (T0 - DT, T0, False, False),        # names an older state: stale
    (None, T0, False, False),           # names none (a foreign publisher): stale
])
def test_fresh_means_the_command_of_the_last_state(tag, arrival, fresh, by_deadline):
    w = _watch()
    w.offer(TAU, tag, arrival)
    w.plan(M0 + DT, arrival, 0, (M0, T0), T0)
    assert w.n['fresh'] == int(fresh)
    assert w.n['fresh_by_deadline'] == int(by_deadline)
    assert w.n['stale_cycles'] == int(not fresh)


def test_reset_forgets_the_command():
    w = _watch()
    w.offer(TAU, T0, T0)
    w.reset(T0 + 5)
    assert w.plan(M0 + DT, T0 + 6, 0, (M0, T0), T0)[1] is None


@pytest.mark.parametrize('tag, last, expected', [(5, 5, TAU), (None, 5, TAU), (4, 5, None)])
def test_lockstep_pairs_a_command_with_the_last_state(tag, last, expected):
    w = _watch()
    assert w.lockstep(TAU, tag, last) == expected
    assert w.n['stale_commands'] == int(expected is None)


def test_lockstep_refuses_a_bad_command_before_pairing():
    w = _watch()
    assert w.lockstep((1.0, 2.0), 4, 5) is None
    assert w.n['bad_commands'] == 1 and w.n['stale_commands'] == 0


@pytest.mark.parametrize('waited, timed_out', [(999, False), (1000, False), (1001, True)])
def test_lockstep_timeout_is_one_hold_step(waited, timed_out):
    w = _watch()
    assert w.lockstep_timed_out(waited, 1000) is timed_out
    assert w.n['lockstep_timeouts'] == w.n['holds'] == int(timed_out)


@pytest.mark.parametrize('age', [0, TIMEOUT + 1, 3600 * 1000 * MS])
def test_forward_semantics_hold_the_last_command_for_ever(age):
    """ros2_control's forward effort controller: no timeout, no safe reaction."""
    w = _watch(held=True)
    w.offer(TAU, T0, T0)
    steps, tau, _ = w.plan(M0 + DT, T0 + age, 0, (M0, T0), T0)
    assert tau == TAU and w.n['holds'] == 0 and w.n['hold_onsets'] == 0


def test_forward_semantics_keep_the_drive_braked_until_the_first_command_since_reset():
    """
    Nothing has written an effort yet: the drive's brake holds, not zero effort.

    A real drive is braked until it is enabled; zero effort would let the arm fall.
    """
    w = _watch(held=True)
    assert w.plan(M0 + DT, T0, 0, (M0, T0), T0)[1] is None     # the safe reaction
    assert w.n['braked_steps'] == 1 and w.n['holds'] == w.n['hold_onsets'] == 0
    w.offer(TAU, T0, T0)
    assert w.plan(M0 + 2 * DT, T0, 1, (M0, T0), T0)[1] == TAU
    w.reset(T0 + 1)      # deactivated and activated again: braked until a new command
    assert w.plan(M0 + 3 * DT, T0 + 2, 2, (M0, T0), T0)[1] is None
    assert w.n['braked_steps'] == 2 and w.n['holds'] == w.n['hold_onsets'] == 0


def test_the_counts_are_the_documented_ones():
    assert set(_watch().n) == set(COUNTS) | {'hold_onset_age_ms'}


@pytest.mark.parametrize('data, fault', [((1.0, 2.0), True), ((1.0,) * 4, True),
                                         ((math.nan, 0.0, 0.0), False)])
def test_forward_a_command_of_the_wrong_length_is_a_fault_and_zero(data, fault):
    """The controller manager deactivates an effort controller whose update fails on one."""
    w = _watch(held=True)
    w.offer(TAU, T0, T0)
    assert not w.offer(data, None, T0 + 1)
    assert (w.fault is not None) is fault
    # a wrong length: zero from now on (the deactivation's); a non-finite one: ignored
    expected = (0.0, 0.0, 0.0) if fault else TAU
    assert w.plan(M0 + DT, T0 + 2, 0, (M0, T0), T0)[1] == expected
    w.reset(T0 + 3)
    assert w.fault is None


def test_drive_semantics_know_no_fault():
    w = _watch()
    w.offer((1.0, 2.0), None, 5)
    assert w.fault is None and w.n['bad_commands'] == 1
