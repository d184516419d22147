"""
A periodic loop on its own thread, sleeping to absolute deadlines (the plant's 1 kHz tick).

An executor timer costs an executor wake-up, a queued event and the executor's dispatch
per tick (docs/benchmarks.md: about twice a plain sleep loop's CPU). This thread sleeps
until the next deadline on the monotonic clock (``time.sleep`` is ``clock_nanosleep``
there), calls the tick, and computes the following deadline from the previous one, not from
the wake-up, so jitter does not accumulate; a tick that overran its period is followed at
once by the next one (the callback integrates what is due). `align` puts the deadlines on a
given grid (the plant's: its steps end at start + k periods), so a tick runs just after the
end of its step rather than at an arbitrary phase of it.

`adopt_policy`, called from another thread (the executor's, after the node applied its
realtime options to it), gives the loop that thread's scheduling policy, priority (plus a
boost) and CPU affinity, so ``realtime_scope: thread`` covers the loop too (``process``
does already: the loop's thread exists when the options are applied to every thread).
"""

import os
import threading
import time

__all__ = ['DeadlineLoop']


class DeadlineLoop:
    """
    Call ``tick()`` every ``period_ns`` on a daemon thread until `stop`.

    Parameters
    ----------
    period_ns : int
        Period, ns.
    tick : callable
        Called with no argument at each deadline; its exceptions end the loop (and are
        re-raised in the thread, so they are printed).
    name : str
        Thread name.

    """

    def __init__(self, period_ns, tick, name='tick'):
        self.period_ns = int(period_ns)
        self._tick = tick
        self._stop = threading.Event()
        self._origin = time.monotonic_ns()  # deadlines: origin + k * period
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self):
        self._thread.start()
        return self

    def stop(self, timeout=1.0):
        """Ask the loop to end and wait for it (at most ``timeout`` s)."""
        self._stop.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def align(self, origin_ns):
        """
        Put the deadlines on ``origin_ns + k * period`` (monotonic ns) from the next tick on.

        Safe from another thread: the loop reads the origin before each sleep, so the tick
        already waiting runs on the old grid and every later one on the new.
        """
        self._origin = int(origin_ns)

    def adopt_policy(self, boost=0):
        """
        Give the loop the calling thread's policy and affinity; return whether it took.

        Under a realtime policy the loop gets ``boost`` priority levels more than the
        calling thread (capped at the policy's maximum): SCHED_FIFO threads of one priority
        never preempt each other, so the thread with the deadline is put above the ones
        that serve it (the executor, the DDS threads).
        """
        tid = self._thread.native_id
        if tid is None:
            return False
        try:
            policy, param = os.sched_getscheduler(0), os.sched_getparam(0)
            if boost and policy in (os.SCHED_FIFO, os.SCHED_RR):
                top = os.sched_get_priority_max(policy)
                param = os.sched_param(min(param.sched_priority + boost, top))
            os.sched_setscheduler(tid, policy, param)
            os.sched_setaffinity(tid, os.sched_getaffinity(0))
        except OSError:  # the loop ended, or no permission: it keeps its scheduling
            return False
        return True

    def _run(self):
        period = self.period_ns
        origin = None
        while not self._stop.is_set():
            now = time.monotonic_ns()
            if self._origin != origin:  # (re)aligned: the first grid point after now
                origin = self._origin
                deadline = origin + ((now - origin) // period + 1) * period
            if deadline > now:
                time.sleep((deadline - now) * 1e-9)
            self._tick()
            deadline += period
            now = time.monotonic_ns()
            if now - deadline > 50 * period:  # far behind (a stall): the grid point just past
                deadline = origin + (now - origin) // period * period
