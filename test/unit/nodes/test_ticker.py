"""The plant's deadline loop (`puma_fuzzy_ctc.nodes.ticker.DeadlineLoop`); no timing bounds."""

import os
import threading
import time

import pytest

from puma_fuzzy_ctc.nodes.ticker import DeadlineLoop


def test_ticks_on_its_own_thread_until_stopped():
    threads, done = [], threading.Event()

    def tick():
        threads.append(threading.get_ident())
        if len(threads) >= 5:
            done.set()

    loop = DeadlineLoop(1_000_000, tick).start()
    assert done.wait(30.0), 'the loop did not tick five times in 30 s'
    loop.stop()
    n = len(threads)
    time.sleep(0.05)
    assert len(threads) == n          # stopped: no tick after stop() returned
    assert set(threads) == {threads[0]} and threads[0] != threading.get_ident()


def test_deadlines_are_absolute_a_slow_tick_does_not_shift_the_grid():
    # ticks 1 ms apart; one tick takes 20 ms: the loop runs the missed deadlines at once
    # after it (deadline += period), so after N ticks the elapsed time is about N ms, not
    # N ms + the overrun; checked loosely by counting deadlines behind the clock
    stamps = []
    slow = [True]

    def tick():
        stamps.append(time.monotonic_ns())
        if slow[0] and len(stamps) == 3:
            slow[0] = False
            time.sleep(0.02)

    loop = DeadlineLoop(1_000_000, tick).start()
    deadline = time.monotonic() + 30.0
    while len(stamps) < 25 and time.monotonic() < deadline:
        time.sleep(0.01)
    loop.stop()
    assert len(stamps) >= 25
    gaps = [b - a for a, b in zip(stamps[3:18], stamps[4:19])]
    # right after the 20 ms tick, the missed deadlines run back to back (< 1 ms apart; a
    # loop that slept a period after each tick would never have a gap under 1 ms)
    assert min(gaps) < 1_000_000


def test_adopt_policy_before_start_is_refused_quietly():
    loop = DeadlineLoop(1_000_000, lambda: None)
    assert loop.adopt_policy() is False
    loop.start()
    assert loop.adopt_policy() in (True, False)   # permitted or not: never raises
    loop.stop()


class _FakeTime:
    """A clock that only moves when the loop sleeps (or a tick says so): exact deadlines."""

    def __init__(self, start_ns):
        self.now = start_ns

    def monotonic_ns(self):
        return self.now

    def sleep(self, seconds):
        self.now += int(round(seconds * 1e9))


def _run_fake(monkeypatch, start_ns, n, on_tick=lambda loop, k: None, origin=None):
    from puma_fuzzy_ctc.nodes import ticker
    fake = _FakeTime(start_ns)
    monkeypatch.setattr(ticker, 'time', fake)
    ticks, done = [], threading.Event()

    def tick():
        ticks.append(fake.now)
        on_tick(loop, len(ticks))
        if len(ticks) >= n:
            loop._stop.set()
            done.set()

    loop = ticker.DeadlineLoop(1_000_000, tick)
    if origin is not None:
        loop.align(origin)
    loop.start()
    assert done.wait(30.0)
    loop.stop()
    return ticks


def test_aligned_deadlines_are_the_grid_points_after_the_origin(monkeypatch):
    # the grid starts at 5.0003 ms: every tick lands on 5.0003 + k ms, none between
    ticks = _run_fake(monkeypatch, 7_200_000, 5, origin=5_000_300)
    assert ticks == [8_000_300, 9_000_300, 10_000_300, 11_000_300, 12_000_300]


def test_align_while_running_moves_the_later_ticks_onto_the_new_grid(monkeypatch):
    def realign(loop, k):
        if k == 2:
            loop.align(40_000_700)   # a new origin, phase 0.7 ms
    ticks = _run_fake(monkeypatch, 0, 5, realign)
    # two ticks on the loop's own grid (its start), then the grid point after the clock on
    # the new one: the tick after align() comes at 40.0007 ms - k ms for the least k
    assert ticks[:2] == [1_000_000, 2_000_000]
    assert ticks[2:] == [2_000_700, 3_000_700, 4_000_700]


def test_a_stall_resynchronises_onto_the_grid_not_onto_the_clock(monkeypatch):
    from puma_fuzzy_ctc.nodes import ticker

    def on_tick(loop, k):
        if k == 2:
            ticker.time.sleep(0.1234567)   # a 123 ms tick: far behind (over 50 periods)
    ticks = _run_fake(monkeypatch, 0, 4, on_tick, origin=300)
    assert ticks[:2] == [300, 1_000_300]
    # after the stall (clock at 124.457 ms) the grid point just past runs at once, and the
    # next tick is on the grid again (not 1 ms after the clock)
    assert ticks[2] == 124_457_000 and ticks[3] == 125_000_300


def test_adopt_policy_boosts_a_realtime_priority_by_the_given_levels():
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(10))
    except OSError:
        pytest.skip('SCHED_FIFO not permitted here (CI runs as root)')
    try:
        done = threading.Event()
        loop = DeadlineLoop(1_000_000, lambda: done.wait(5.0)).start()
        time.sleep(0.01)   # let the thread exist
        assert loop.adopt_policy(boost=1)
        tid = loop._thread.native_id
        assert os.sched_getscheduler(tid) == os.SCHED_FIFO
        assert os.sched_getparam(tid).sched_priority == 11
        done.set()
        loop.stop()
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
