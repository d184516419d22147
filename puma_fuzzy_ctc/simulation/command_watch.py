"""
The plant's command watch: which command the drive applies over the steps that are due.

The plant node converts messages and keeps the clock; what it does with a command is
decided here, without ROS, so that the decisions can be tested in process:

- **validity** (`CommandWatch.parse`, the one check of a command): 3 finite numbers, else
  ignored and counted as ``bad_commands`` (the last good command stays);
- **freshness** (realtime): a command is applied while it is younger than ``timeout_ns``
  (``command_timeout``); older, or none, gives the drive's safe reaction (``tau`` None),
  counted per step as ``holds``, and its onset as ``hold_onsets`` with the age of the last
  command then (``hold_onset_age_ms``). Commands received before ``accept_after`` (sent
  to an inactive plant) are never applied (``inactive_commands``);
- **catch-up** (realtime): the ticks' deadlines are the ends of the steps; a late tick
  integrates every step that is due, at most `MAX_CATCH_UP`, with one command; a tick more
  than half a step after its deadline is an ``overrun`` (its steps ``late_steps``);
- **counts** of fresh steps: the step after a state whose command names that state
  (``fresh``; ``fresh_by_deadline`` if it had also arrived by the step's end), the others
  ``stale_cycles``;
- **lockstep**: a command naming a state other than the last is ``stale_commands``; a wait
  longer than the lockstep timeout is one step of the safe reaction (``lockstep_timeouts``);
  how far the plant may run ahead of the recorder writing its bag is `RecorderPace`'s;
- **forward semantics** (``held=True``, ros2_control's forward effort controller): the
  last good command is applied for ever (no timeout, no safe reaction). Before the first
  command since the last `reset` (an activation) nothing has written an effort yet: the
  drive stays braked, as a real drive does until it is enabled with a first effort (the
  drive's safe reaction, counted as ``braked_steps``, apart from ``holds``, which count a
  lost command). A command of the wrong length sets ``fault`` (the controller manager
  deactivates an effort controller whose update fails on one) and zero effort, as the
  effort controller writes on its deactivation, until a `reset`.

Times are integer nanoseconds: ``mono`` the monotonic clock of the deadlines, ``now`` the
clock of the commands' arrival times (the system clock in realtime, as DDS stamps them).
"""

import math

__all__ = ['CommandWatch', 'RecorderPace', 'MAX_CATCH_UP', 'COUNTS', 'PACE_COUNTS',
           'finite_command']

#: Steps a late realtime tick integrates at most (50 ms); beyond, the simulation lags.
MAX_CATCH_UP = 50
#: The watch's counters (the plant's diagnostics report them).
COUNTS = ('fresh', 'fresh_by_deadline', 'stale_cycles', 'holds', 'hold_onsets',
          'overruns', 'late_steps', 'lockstep_timeouts', 'stale_commands', 'bad_commands',
          'inactive_commands', 'braked_steps')

#: `RecorderPace`'s counters (the plant's diagnostics report them).
PACE_COUNTS = ('pace_waits', 'pace_timeouts')

_ZERO = (0.0, 0.0, 0.0)


def finite_command(data):
    """Return whether ``data`` (a sequence or None) is exactly 3 finite numbers."""
    return (data is not None and len(data) == 3 and math.isfinite(data[0])
            and math.isfinite(data[1]) and math.isfinite(data[2]))


class CommandWatch:
    """
    Freshness, timeout, catch-up and hold decisions of one plant, with their counts.

    Parameters
    ----------
    dt_ns : int
        Step length, ns.
    timeout_ns : int
        Age beyond which a command is not applied (realtime, drive semantics).
    held : bool
        Forward semantics: a command is applied until the next one, never timed out.

    Attributes
    ----------
    n : dict
        Counters `COUNTS` (plus ``hold_onset_age_ms``), never reset by `reset`.
    command : tuple or None
        The latest good command: (3 floats, stamp its label names or None, arrival ns).
    fault : str or None
        Forward semantics: why the effort controller must deactivate (a wrong length).

    """

    def __init__(self, dt_ns, timeout_ns, held=False):
        self.n = dict.fromkeys(COUNTS, 0)
        self.n['hold_onset_age_ms'] = 0.0
        self.configure(dt_ns, timeout_ns, held)
        self.reset(0)

    def configure(self, dt_ns, timeout_ns, held=False):
        """Set step length, timeout (ns) and semantics (takes effect on the next tick)."""
        self.dt_ns = int(dt_ns)
        self.timeout_ns = int(timeout_ns)
        self.held = bool(held)

    def reset(self, accept_after):
        """Forget the command; accept only commands received at or after ``accept_after``."""
        self.command = None
        self.fault = None
        self.accept_after = accept_after
        self.holding = False

    def parse(self, data):
        """Return ``data`` if it is 3 finite numbers, else None (counted ``bad_commands``)."""
        if finite_command(data):
            return data
        self.n['bad_commands'] += 1
        return None

    def offer(self, data, tag, received):
        """
        Keep a realtime command (values ``data``, naming state ``tag``) received at ``received``.

        Returns whether it was kept: not if sent before ``accept_after`` (counted
        ``inactive_commands``) or if not 3 finite numbers (``bad_commands``; with
        ``held``, a wrong length also sets ``fault``).
        """
        if received < self.accept_after:
            self.n['inactive_commands'] += 1
            return False
        if self.parse(data) is None:
            if self.held and data is not None and len(data) != 3:
                self.command = None   # zero, as the deactivated effort controller writes
                self.fault = f'a command of {len(data)} values for 3 joints'
            return False
        self.command = (data, tag, received)
        return True

    def plan(self, mono, now, steps, grid, last_stamp):
        """
        Decide a realtime tick: return None (nothing due) or (steps, tau, command age).

        ``steps`` the plant has integrated so far; ``grid`` is (monotonic, ROS) time of step
        0, ns; ``last_stamp`` the stamp of the last published state. ``tau`` None means the
        safe reaction; the age (ns) is None then.
        """
        t0_mono, t0 = grid
        dt = self.dt_ns
        deadline = t0_mono + (steps + 1) * dt
        if mono < deadline:  # the tick already waiting when the grid was set
            return None
        count = min((mono - deadline) // dt + 1, MAX_CATCH_UP)
        late = mono - deadline > dt // 2
        n = self.n
        if late:  # more than half a step after its deadline: none of its steps is fresh
            n['overruns'] += 1
            n['late_steps'] += count
        cmd = self.command
        if cmd is None and self.held and self.fault is not None:
            return count, _ZERO, None   # deactivated on the fault: it wrote zero
        if cmd is None and self.held:
            n['braked_steps'] += count  # braked until a first effort comes
            return count, None, None
        if cmd is None or (not self.held and now - cmd[2] > self.timeout_ns):
            n['holds'] += count
            if not self.holding and cmd is not None:  # the watchdog's reaction begins
                self.holding = True
                n['hold_onsets'] += 1
                n['hold_onset_age_ms'] = (now - cmd[2]) * 1e-6
            return count, None, None
        self.holding = False
        if not late and cmd[1] == last_stamp:
            n['fresh'] += 1
            n['stale_cycles'] += count - 1
            if cmd[2] <= t0 + (steps + 1) * dt:  # it had arrived when the step ended
                n['fresh_by_deadline'] += 1
        else:
            n['stale_cycles'] += count
        return count, cmd[0], now - cmd[2]

    def lockstep(self, data, tag, last_stamp):
        """Return the torque to step with for a lockstep command, or None (refused, counted)."""
        if self.parse(data) is None:
            return None
        if tag is not None and tag != last_stamp:
            self.n['stale_commands'] += 1
            return None
        return data

    def lockstep_timed_out(self, waited_ns, timeout_ns):
        """Return whether a lockstep wait of ``waited_ns`` calls for one safe step (counted)."""
        if waited_ns <= timeout_ns:
            return False
        self.n['lockstep_timeouts'] += 1
        self.n['holds'] += 1
        return True


class RecorderPace:
    """
    Lockstep: how far the plant may run ahead of the recorder that writes its bag.

    Nothing but the round trip paces a lockstep plant (about 4000 steps/s), and the
    writers keep the last 100 samples (`puma_fuzzy_ctc.nodes.qos.WRITER_DEPTH`) without
    waiting for a reader: a recorder kept off the CPU for longer than those 25 ms lost a
    burst of states, commands and /clock (issue 25, docs/reliability.md). The recorder
    reports its progress, the stamp up to which it has written all three
    (`puma_fuzzy_ctc.bags.recording.RecordedProgress`); the plant steps past a state only
    while that state is at most ``lead_ns`` ahead of the progress, so no writer ever holds
    more than the lead of samples the recorder has not taken. Nothing waits without a
    report (no recorder, or none since a timeout); a wait longer than ``timeout_ns`` of
    wall time steps anyway (``pace_timeouts``) and forgets the progress until the next
    report, so a recorder that died costs one timeout, not one per step.

    Times are integer nanoseconds: stamps are the states' (simulated), ``now`` any
    monotonic wall clock. A ``lead_ns`` of 0 turns pacing off.
    """

    def __init__(self, lead_ns=0, timeout_ns=0):
        self.n = dict.fromkeys(PACE_COUNTS, 0)
        self.configure(lead_ns, timeout_ns)
        self.reset()

    def configure(self, lead_ns, timeout_ns):
        """Set the lead (simulated ns; 0: off) and the longest wait (wall ns)."""
        self.lead_ns = int(lead_ns)
        self.timeout_ns = int(timeout_ns)

    def reset(self):
        """Forget the progress and any kept command (a new run, a new arm)."""
        self.progress = None
        self.pending = None

    def report(self, stamp):
        """Take the recorder's progress: it has written everything up to ``stamp``."""
        if self.progress is None or stamp > self.progress:
            self.progress = stamp

    def _ahead(self, last_stamp):
        return (self.lead_ns > 0 and self.progress is not None
                and last_stamp - self.progress > self.lead_ns)

    def admit(self, tau, last_stamp, now):
        """
        Return ``tau`` if the plant may step past state ``last_stamp`` now, else None.

        A command held back is kept (counted ``pace_waits``) until `release` lets it go.
        """
        if not self._ahead(last_stamp):
            return tau
        self.pending = (tau, now)
        self.n['pace_waits'] += 1
        return None

    def release(self, last_stamp, now):
        """
        Return the kept command if it may go now, else None.

        It goes once the progress is within the lead of ``last_stamp``, or after
        ``timeout_ns`` (counted ``pace_timeouts``; the progress is forgotten).
        """
        if self.pending is None:
            return None
        tau, since = self.pending
        if self._ahead(last_stamp):
            if now - since <= self.timeout_ns:
                return None
            self.n['pace_timeouts'] += 1
            self.progress = None
        self.pending = None
        return tau

    @property
    def waiting(self):
        """Whether a command is kept back for the recorder."""
        return self.pending is not None
