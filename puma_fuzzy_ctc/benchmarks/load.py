"""
A busy host on purpose: bursts that take a given share of every CPU above the nodes' priority.

These machines share their host: in bursts the hypervisor takes 10-30 % of each CPU (the
``steal`` column of ``/proc/stat``), and then even a bare rclpy pair misses half its 1 kHz
answers. `BurstLoad` reproduces that on demand, so that the suite and the loop can be
judged on a busy host whenever one is wanted, not only when the host happens to be busy:

- one spinner process per CPU, pinned to it, at ``SCHED_FIFO`` `DEFAULT_PRIORITY` (above
  the plant's tick at 51 and the nodes at 50, as the hypervisor is above everything in the
  guest), falling back to normal scheduling where that is not permitted (reported);
- each spinner busy-loops ``share`` % of every ``period_ms`` window, in one burst placed at
  a random point of the window (seeded), and sleeps the rest, so over any window the CPU
  is taken in the given share and no process of ours can run on it during a burst;
- the window's figures: each spinner's own CPU share, and from ``/proc/stat`` the share of
  all CPU time that was busy and the share the hypervisor took (steal).

``puma-fuzzy-ctc load --share 20 -- make test`` runs a command under the load;
``bench loop --burst-load 20`` runs the loop benchmark under it.
"""

import json
import os
import random
import signal
import subprocess
import sys
import time

__all__ = ['BurstLoad', 'Background', 'DEFAULT_PERIOD_MS', 'DEFAULT_PRIORITY', 'cpu_times',
           'steal_share', 'busy_share', 'check_share']

#: Scheduling priority of the spinners: above every thread of the loop (plant tick 51).
DEFAULT_PRIORITY = 90
#: Window of one burst, ms: 20 % takes one 4 ms burst out of every 20 ms.
DEFAULT_PERIOD_MS = 20.0
#: A spinner whose parent is gone stops at its next window (no orphan keeps loading a CPU).
_SPIN_FLAG = '--spin'


def cpu_times():
    """
    Return ``(steal, idle, total)`` CPU time of all CPUs since boot in clock ticks, or None.

    ``idle`` counts idle and iowait; guest time is inside user and nice (``/proc/stat``).
    """
    try:
        with open('/proc/stat') as f:
            fields = f.readline().split()
    except OSError:
        return None
    if fields[:1] != ['cpu'] or len(fields) < 9:
        return None
    # user nice system idle iowait irq softirq steal
    ticks = [int(x) for x in fields[1:9]]
    return ticks[7], ticks[3] + ticks[4], sum(ticks)


def steal_share(before, after):
    """Percent of the CPU time between two `cpu_times` the hypervisor gave to others."""
    if before is None or after is None or after[-1] <= before[-1]:
        return float('nan')
    return 100.0 * (after[0] - before[0]) / (after[-1] - before[-1])


def busy_share(before, after):
    """Percent of the CPU time between two `cpu_times` that was not idle (steal included)."""
    if before is None or after is None or after[-1] <= before[-1]:
        return float('nan')
    return 100.0 * (1.0 - (after[1] - before[1]) / (after[-1] - before[-1]))


def check_share(value, flag='--share'):
    """Return ``value`` as a share in 0..95 %, or raise a one-line `UserError`."""
    from puma_fuzzy_ctc.errors import UserError
    try:
        share = float(value)
    except (TypeError, ValueError):
        raise UserError(f'{flag} must be a number of percent within 0..95; got {value!r}') \
            from None
    # the kernel keeps 5 % of each second for normal tasks (sched_rt_runtime_us): above
    # that a FIFO spinner would be throttled and the share would be a lie
    if not 0.0 <= share <= 95.0:
        raise UserError(f'{flag} must be within 0..95 % (the kernel throttles realtime '
                        f'tasks above 95 %); got {share:g}')
    return share


class BurstLoad:
    """
    Take ``share`` % of every CPU in bursts while the block runs.

    Parameters
    ----------
    share : float
        Percent of each CPU taken, 0..95 (0: no spinner is started).
    period_ms : float
        Window of one burst, ms.
    priority : int
        ``SCHED_FIFO`` priority of the spinners (1..99); 0 runs them at normal priority.
    seed : int
        Seed of the bursts' places in their windows (spinner ``i`` uses ``seed + i``).
    cpus : iterable of int, optional
        CPUs to load; default every CPU this process may run on.

    Attributes
    ----------
    report : dict
        After the block: ``share``, ``period_ms``, ``priority``, ``seed``, ``cpus``,
        ``seconds``, ``policy`` (``fifo`` or ``normal`` per spinner), ``spinner_busy_share``
        (per spinner, %), ``cpu_busy_share`` and ``cpu_steal_share`` (all CPUs, %).

    """

    def __init__(self, share, period_ms=DEFAULT_PERIOD_MS, priority=DEFAULT_PRIORITY,
                 seed=0, cpus=None):
        self.share = check_share(share)
        self.period_ms = float(period_ms)
        self.priority = int(priority)
        self.seed = int(seed)
        self.cpus = sorted(os.sched_getaffinity(0) if cpus is None else cpus)
        self.report = {}
        self._procs = []

    def __enter__(self):
        self.start()
        return self

    def __exit__(self, *exc):
        self.stop()

    def start(self):
        """Start one spinner per CPU (none at share 0)."""
        self._t0, self._cpu0 = time.monotonic(), cpu_times()
        if self.share <= 0.0:
            return
        for i, cpu in enumerate(self.cpus):
            cmd = [sys.executable, '-m', __name__, _SPIN_FLAG, str(cpu), repr(self.share),
                   repr(self.period_ms), str(self.priority), str(self.seed + i),
                   str(os.getpid())]
            self._procs.append(subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                stdin=subprocess.DEVNULL, text=True))
        for proc in self._procs:   # the load is in place before the block's work starts
            proc.stdout.readline()

    def stop(self):
        """Stop the spinners and fill `report`."""
        spinners = []
        for proc in self._procs:
            proc.send_signal(signal.SIGTERM)
        for proc in self._procs:
            try:
                out, _ = proc.communicate(timeout=10.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                out, _ = proc.communicate()
            try:
                spinners.append(json.loads(out.strip().splitlines()[-1]))
            except (ValueError, IndexError):
                spinners.append({'policy': 'failed', 'busy_share': float('nan')})
        self._procs = []
        cpu1 = cpu_times()
        self.report = {
            'share': self.share, 'period_ms': self.period_ms, 'priority': self.priority,
            'seed': self.seed, 'cpus': self.cpus,
            'seconds': round(time.monotonic() - self._t0, 3),
            'policy': [s['policy'] for s in spinners],
            'spinner_busy_share': [round(s['busy_share'], 2) for s in spinners],
            'cpu_busy_share': round(busy_share(self._cpu0, cpu1), 2),
            'cpu_steal_share': round(steal_share(self._cpu0, cpu1), 3)}
        return self.report

    def summary(self):
        """One line: what was taken and what the window's CPUs did."""
        r = self.report
        if not r.get('policy'):
            return (f"load: none; CPUs busy {r.get('cpu_busy_share', float('nan')):.1f} %, "
                    f"steal {r.get('cpu_steal_share', float('nan')):.2f} % over "
                    f"{r.get('seconds', 0):.0f} s")
        taken = '/'.join(f'{s:.1f}' for s in r['spinner_busy_share'])
        policy = ', '.join(sorted(set(r['policy'])))
        return (f"load: {r['share']:g} % of {len(r['cpus'])} CPUs in bursts every "
                f"{r['period_ms']:g} ms ({policy}, priority {r['priority']}, seed {r['seed']}) "
                f"for {r['seconds']:.0f} s: spinners took {taken} %, CPUs busy "
                f"{r['cpu_busy_share']:.1f} %, steal {r['cpu_steal_share']:.2f} %")


class Background:
    """
    ``n`` busy-looping Python processes while the block runs.

    Normal priority, or with ``idle`` SCHED_IDLE: they then get a CPU only when no other
    thread wants it (set before the block starts).
    """

    def __init__(self, n, idle=False):
        self.n, self.idle, self.procs = n, idle, []

    def __enter__(self):
        for _ in range(self.n):
            proc = subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            self.procs.append(proc)
            if self.idle:
                os.sched_setscheduler(proc.pid, os.SCHED_IDLE, os.sched_param(0))
        return self

    def __exit__(self, *exc):
        for proc in self.procs:
            proc.kill()
            proc.wait()
        self.procs = []


def _set_policy(priority):
    if priority <= 0:
        return 'normal'
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
        return 'fifo'
    except (PermissionError, OSError):
        return 'normal'


def _spin(cpu, share, period_ms, priority, seed, parent):
    """Spinner body: burst ``share`` % of each window on ``cpu`` until SIGTERM."""
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the parent decides when we stop
    os.sched_setaffinity(0, {cpu})
    policy = _set_policy(priority)
    print('ready', flush=True)
    rng = random.Random(seed)
    period, busy = period_ms / 1000.0, share / 100.0 * period_ms / 1000.0
    wall0, cpu0 = time.monotonic(), time.thread_time()
    window = wall0
    while not stop and os.getppid() == parent:
        start = window + rng.uniform(0.0, period - busy)
        now = time.monotonic()
        if start > now:
            time.sleep(start - now)
        end = start + busy
        while time.monotonic() < end:
            pass
        window += period
        if window < time.monotonic() - period:   # fell behind (suspended): no catch-up burst
            window = time.monotonic()
    wall = time.monotonic() - wall0
    taken = 100.0 * (time.thread_time() - cpu0) / wall if wall > 0 else float('nan')
    print(json.dumps({'cpu': cpu, 'policy': policy, 'busy_share': taken}), flush=True)


if __name__ == '__main__' and sys.argv[1:2] == [_SPIN_FLAG]:
    _a = sys.argv[2:]
    _spin(int(_a[0]), float(_a[1]), float(_a[2]), int(_a[3]), int(_a[4]), int(_a[5]))
