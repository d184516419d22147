"""
Fixtures of the ROS tests: a domain id per test, processes stopped and checked, probes.

The helpers themselves are in test/ros/harness.py (the domain table, `start_node`,
`Probe`); test files import what they use from there and keep only what they test.
"""

import os
import signal
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import Probe, next_domain  # noqa: E402

from puma_fuzzy_ctc.graph.launcher import Graph, stop_process  # noqa: E402


@pytest.fixture
def domain_id(request):
    """Return a ROS domain id of this module's row of `harness.DOMAINS`, new each test."""
    return next_domain(request.module.__name__)


@pytest.fixture
def procs():
    """
    Collect the processes (or graphs) a test starts; stop them at teardown.

    Processes get SIGINT, then SIGTERM, then SIGKILL (`stop_process`); the teardown fails if
    one is still running afterwards, so no test leaves a node behind.
    """
    started = []
    yield started
    for item in reversed(started):
        if isinstance(item, Graph):
            item.stop(grace=5.0, term_wait=2.0, drain=0.0)
        else:
            stop_process(item, grace=3.0, term_wait=3.0)
    left = [p for item in started
            for p in (item.procs.values() if isinstance(item, Graph) else [item])
            if p.poll() is None]
    assert not left, f'{len(left)} process(es) left running'


@pytest.fixture
def probe_factory(monkeypatch):
    """``make(domain_id, **options)`` -> a `harness.Probe`, closed at teardown."""
    made = []

    def make(domain_id, **options):
        p = Probe(domain_id, monkeypatch, **options)
        made.append(p)
        return p
    yield make
    for p in made:
        p.close()


def _children():
    """Pids of this process's live child processes (Linux /proc)."""
    me, out = os.getpid(), []
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == me and fields[0] != 'Z':
            out.append(int(entry))
    return out


def _kill(pid):
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            break
        end = time.monotonic() + 3
        while time.monotonic() < end and pid in _children():
            time.sleep(0.05)
        if pid not in _children():
            break
    try:
        os.waitpid(pid, os.WNOHANG)
    except ChildProcessError:
        pass


@pytest.fixture(autouse=True)
def no_process_left():
    """Fail a test that leaves a child process running, after stopping it."""
    before = set(_children())
    yield
    left = [pid for pid in _children() if pid not in before]
    for pid in left:
        _kill(pid)
    assert not left, f'processes left running: {left}'
