"""The bare pair's scheduling and its sides' failures (`puma_fuzzy_ctc.benchmarks.bare_pair`)."""

import os
import subprocess
from pathlib import Path

import pytest

from puma_fuzzy_ctc.benchmarks import bare_pair
from puma_fuzzy_ctc.errors import LaunchError


def test_an_invalid_priority_is_refused_without_raising():
    # 150 is outside SCHED_FIFO's 1..99, as root or not (EINVAL, or EPERM first): no thread
    # of this process is ever put under SCHED_FIFO
    before = os.sched_getscheduler(0)
    text = bare_pair._set_priority(150)
    assert text.startswith('SCHED_OTHER (SCHED_FIFO 150 refused')
    assert os.sched_getscheduler(0) == before


def test_normal_priority_is_left_alone():
    assert bare_pair._set_priority(0) == 'SCHED_OTHER'


class _FakeSide:
    """A side of the pair that exits at once: the echo with code 3, the publisher with 0."""

    def __init__(self, cmd, env=None):
        role = cmd[3]
        out = Path(cmd[cmd.index('--out') + 1])
        self.returncode = 3 if role == 'echo' else 0
        if self.returncode == 0:
            out.write_text('{}')

    def wait(self, timeout=None):
        return self.returncode

    def poll(self):
        return self.returncode


def test_a_failed_side_is_named_with_its_exit_code(monkeypatch):
    monkeypatch.setattr(subprocess, 'Popen', _FakeSide)
    with pytest.raises(LaunchError, match='the echo side exited with code 3'):
        bare_pair.run_pair(0.1, 0.0, domain_id=200)


def test_a_deadline_the_timer_skipped_is_a_missed_step(monkeypatch):
    """
    The pair counts fresh steps per 1 ms deadline, as the plant steps every millisecond.

    Ten ticks a millisecond apart, each with the answer to the state before it, then a
    tick 4 ms late (rcl's timer skips the 3 deadlines it passed), then five on time: 19
    deadlines, 15 of them fresh (the late tick is not), where a share of the 16 ticks
    would say 15 / 16.
    """
    from types import SimpleNamespace
    clock = [1_000_000_000]
    monkeypatch.setattr(bare_pair.time, 'perf_counter_ns', lambda: clock[0])
    monkeypatch.setattr(bare_pair.time, 'monotonic_ns', lambda: clock[0])
    monkeypatch.setattr(bare_pair.time, 'time_ns', lambda: clock[0])
    stamp = SimpleNamespace(sec=0, nanosec=0)
    ticks = bare_pair._Ticks(SimpleNamespace(header=SimpleNamespace(stamp=stamp)),
                             SimpleNamespace(publish=lambda msg: None), None)
    ticks.grid, ticks.recording = clock[0], True

    def tick(after_ms):
        label = ticks.last_label
        if label is not None:       # the echo's answer to the last state
            ticks.on_callback(SimpleNamespace(layout=SimpleNamespace(
                dim=[SimpleNamespace(label=label)])))
        clock[0] += after_ms * 1_000_000
        ticks.on_timer()
    tick(0)
    for after in [1] * 10 + [4] + [1] * 5:
        tick(after)
    assert (ticks.steps, ticks.deadlines(), ticks.fresh) == (16, 19, 15)
    assert ticks.fresh_share() == pytest.approx(100.0 * 15 / 19)
