"""
The plant's command watch (simulation/command_watch.py), in process, without ROS.

Each case is a situation the plant node meets around its tick; the expected decision is
derived by hand from the rules the module states (a step of 1 ms, the deadline of step k+1
at t0 + (k + 1) ms, a command fresh while at most ``timeout`` old).
"""

import math

import pytest

from puma_fuzzy_ctc.simulation.command_watch import (
    COUNTS, MAX_CATCH_UP, PACE_COUNTS, CommandWatch, RecorderPace, finite_command)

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


# --- RecorderPace: a lockstep plant no further than its lead ahead of the recorder's bag


NS_S = 1_000_000_000


def _pace(lead_steps=60, timeout=2 * NS_S):
    return RecorderPace(lead_steps * DT, timeout)


def test_the_pace_counts_are_the_documented_ones():
    assert set(_pace().n) == set(PACE_COUNTS)


def test_without_a_report_nothing_waits():
    pace = _pace()
    assert pace.admit(TAU, T0 + 10_000 * DT, 0) == TAU
    assert not pace.waiting and pace.n['pace_waits'] == 0


@pytest.mark.parametrize('ahead, waits', [(0, False), (60, False), (61, True), (500, True)])
def test_a_command_waits_once_the_state_is_more_than_the_lead_ahead(ahead, waits):
    pace = _pace()
    pace.report(T0)
    assert (pace.admit(TAU, T0 + ahead * DT, 5) is None) == waits
    assert pace.waiting == waits and pace.n['pace_waits'] == int(waits)


def test_a_kept_command_goes_when_the_progress_comes_within_the_lead():
    pace = _pace()
    pace.report(T0)
    last = T0 + 61 * DT
    assert pace.admit(TAU, last, 0) is None
    pace.report(T0)                          # no progress: still kept
    assert pace.release(last, 1) is None and pace.waiting
    pace.report(T0 + DT)                     # 60 steps behind: it goes, once
    assert pace.release(last, 2) == TAU
    assert not pace.waiting and pace.release(last, 3) is None
    assert pace.n['pace_timeouts'] == 0


def test_an_older_report_never_moves_the_progress_back():
    pace = _pace()
    pace.report(T0 + 100 * DT)
    pace.report(T0)
    assert pace.progress == T0 + 100 * DT


def test_a_recorder_that_stops_reporting_costs_one_timeout():
    pace = _pace(timeout=2 * NS_S)
    pace.report(T0)
    last = T0 + 100 * DT
    assert pace.admit(TAU, last, 0) is None
    assert pace.release(last, 2 * NS_S) is None          # not longer than the timeout yet
    assert pace.release(last, 2 * NS_S + 1) == TAU
    assert pace.n['pace_timeouts'] == 1 and pace.progress is None
    # the progress is forgotten: the next steps go at once, until the recorder reports again
    assert pace.admit(TAU, last + DT, 3 * NS_S) == TAU
    pace.report(T0 + 2 * DT)
    assert pace.admit(TAU, last + 2 * DT, 4 * NS_S) is None


def test_a_lead_of_zero_never_waits():
    pace = _pace(lead_steps=0)
    pace.report(T0)
    assert pace.admit(TAU, T0 + 10_000 * DT, 0) == TAU


@pytest.mark.parametrize('stalls', [
    [(100, 400)],                       # one long stall: far beyond the writers' 100
    [(k, 80) for k in range(0, 6000, 200)],   # many, each longer than the lead
    [(0, 1000)],                        # stalled before it took the first state
])
def test_a_stalled_recorder_loses_nothing_and_the_run_never_stalls(stalls):
    """
    The protocol end to end, in process: plant, controller and recorder as three queues.

    Each round the plant publishes a state and /clock, the controller answers it, and the
    recorder takes what it is given time for (none while stalled) and reports its progress
    (`RecordedProgress`, every 20 steps). A writer keeps its last 100 samples: a sample
    the recorder has not taken when 100 newer ones are out is lost. With the pace, no
    writer is ever more than the lead (60) ahead of what the recorder took, and the run
    never stalls, because a waiting plant gets its report once the recorder has caught
    up. The plant starts as the node does with a recorder matched: nothing recorded yet.
    """
    from collections import deque

    from puma_fuzzy_ctc.bags.codec import encode_clock, encode_float64_multi_array
    from puma_fuzzy_ctc.bags.recording import RecordedProgress, command_stamp, header_stamp
    from puma_fuzzy_ctc.wire import stamp_tag
    depth, steps = 100, 3000
    stalled = set()
    for start, length in stalls:
        stalled.update(range(start, start + length))
    progress = RecordedProgress({'s': header_stamp, 'c': command_stamp, 'k': header_stamp},
                                20, 's')
    pace = _pace(60)
    queues = {'s': deque(), 'c': deque(), 'k': deque()}
    out = {'s': 0, 'c': 0, 'k': 0}        # published so far per stream
    taken = {'s': 0, 'c': 0, 'k': 0}
    lost = 0
    last = T0
    step = 0
    queues['s'].append(encode_clock(last))   # the initial state (a header stamp first)
    out['s'] = 1
    pace.report(last - 1)    # the plant, activated with a recorder matched: nothing yet

    def plant_steps():       # one step: the new state and its /clock go out
        nonlocal last, step
        last += DT
        step += 1
        for name in ('s', 'k'):
            queues[name].append(encode_clock(last))
            out[name] += 1

    for rnd in range(20 * steps):
        if step == steps:
            break
        # the recorder: while not stalled it takes everything queued, reporting as it goes
        if rnd not in stalled:
            for name, q in queues.items():
                while q:
                    stamp = progress.note(name, q.popleft())
                    taken[name] += 1
                    if stamp is not None:
                        pace.report(stamp)
                        if pace.release(last, rnd) is not None:
                            plant_steps()
        # the controller answers the last state once; the plant admits or keeps it
        if out['c'] < out['s']:
            queues['c'].append(encode_float64_multi_array(TAU, stamp_tag(last)))
            out['c'] += 1
            if pace.admit(TAU, last, rnd) is not None:
                plant_steps()
        # a writer's history: what is older than its last `depth` samples is gone
        for name, q in queues.items():
            while len(q) > depth:
                q.popleft()
                lost += 1
        assert all(out[n] - taken[n] <= 60 + 2 for n in out), (rnd, out, taken)
    assert step == steps, f'the run stalled after {step} steps'
    assert lost == 0 and pace.n['pace_timeouts'] == 0
    assert pace.n['pace_waits'] > 0
