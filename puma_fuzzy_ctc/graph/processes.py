"""
OS side of a run: node command lines, their environment, stopping, CPU time, output files.

Nothing here knows the ROS graph; `puma_fuzzy_ctc.graph.launcher` orchestrates the run
with these. Linux only where it reads ``/proc`` (CPU figures degrade to empty elsewhere).
"""

import ctypes
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from puma_fuzzy_ctc.errors import LaunchError, UserError

__all__ = ['executable_command', 'ros_environment', 'spawn', 'stop_process',
           'stop_processes', 'cpu_seconds', 'busy_seconds', 'set_fifo_priority',
           'check_writable', 'check_output_file', 'remove_bag', 'wait_until']

_PACKAGE = 'puma_fuzzy_ctc'


def executable_command(name):
    """
    Return the command line of node executable ``name``: the one beside this Python.

    Looks in this interpreter's ``bin/`` (pip install), then in the colcon/ament layout
    ``<prefix>/lib/puma_fuzzy_ctc/<name>``; falls back to ``python -m`` on the module.
    """
    here = Path(sys.executable).parent / name
    if here.is_file() and os.access(here, os.X_OK):
        return [str(here)]
    try:
        from ament_index_python.packages import get_package_prefix
        lib = Path(get_package_prefix(_PACKAGE)) / 'lib' / _PACKAGE / name
        if lib.is_file():
            return [str(lib)]
    except Exception:  # noqa: BLE001 - no ament index: fall through to the module
        pass
    return [sys.executable, '-m', f'{_PACKAGE}.nodes.{name}']


def ros_environment(domain_id, base=None):
    """Return the environment of a run's processes: its domain, discovery on this host."""
    env = dict(os.environ if base is None else base)
    env['ROS_DOMAIN_ID'] = str(int(domain_id))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env.pop('ROS_LOCALHOST_ONLY', None)  # deprecated in Jazzy, conflicts with the range
    env.setdefault('PYTHONUNBUFFERED', '1')
    env.setdefault('RCUTILS_COLORIZED_OUTPUT', '0')
    return env


def _die_with_parent():
    """preexec_fn: SIGTERM this child when the launcher dies (Linux prctl)."""
    try:
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def spawn(cmd, log_path, env):
    """Start ``cmd`` in its own session, output to ``log_path``; it dies with us."""
    with open(log_path, 'wb') as log:
        return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, env=env, start_new_session=True,
                                preexec_fn=_die_with_parent)


def wait_until(condition, timeout, step, idle=time.sleep):
    """
    Call ``idle(step)`` until ``condition()`` is true; False if ``timeout`` s pass first.

    ``condition`` is called at least once, and once more at the deadline.
    """
    end = time.monotonic() + timeout
    while not condition():
        left = end - time.monotonic()
        if left <= 0:
            return bool(condition())
        idle(min(step, left))
    return True


def _signal_group(proc, sig):
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


def stop_processes(procs, grace=3.0, term_wait=3.0):
    """
    Stop several process groups together: SIGINT, then SIGTERM, then SIGKILL.

    Each signal goes to every process still running, then all are waited for with one
    deadline (``grace`` after SIGINT, ``term_wait`` after the others). Every ``proc`` must
    have been started in its own session. Returns the exit codes (None only if even
    SIGKILL did not end a process within ``term_wait``).
    """
    procs = list(procs)
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, term_wait),
                      (signal.SIGKILL, term_wait)):
        running = [p for p in procs if p.poll() is None]
        if not running:
            break
        for p in running:
            _signal_group(p, sig)
        wait_until(lambda: all(p.poll() is not None for p in running), wait, 0.01)
    return [p.poll() for p in procs]


def stop_process(proc, grace=3.0, term_wait=3.0):
    """
    Stop ``proc``'s process group: SIGINT, then SIGTERM, then SIGKILL, bounded waits.

    ``proc`` must have been started in its own session (``start_new_session=True``).
    Returns its exit code (None only if even SIGKILL did not end it within ``term_wait``).
    """
    return stop_processes([proc], grace, term_wait)[0]


def cpu_seconds(procs):
    """Return ``{name: user + system CPU seconds}`` of the live processes (Linux /proc)."""
    out = {}
    tick = os.sysconf('SC_CLK_TCK')
    for name, proc in procs.items():
        try:
            with open(f'/proc/{proc.pid}/stat') as f:
                fields = f.read().rsplit(')', 1)[1].split()
            out[name] = (int(fields[11]) + int(fields[12])) / tick
        except (OSError, IndexError, ValueError):
            pass
    return out


def busy_seconds(stat='/proc/stat'):
    """
    Return the CPU seconds all processes of this machine have used, or None.

    User, nice, system, irq and softirq time of every CPU (``/proc/stat``'s first line);
    not idle or iowait, and not steal: that is time the hypervisor gave to another guest
    while this one wanted the CPU (reported apart, as the steal share).
    """
    try:
        with open(stat) as f:
            fields = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    user, nice, system, _idle, _iowait, irq, softirq = (fields + [0] * 7)[:7]
    return (user + nice + system + irq + softirq) / os.sysconf('SC_CLK_TCK')


def set_fifo_priority(procs, priority):
    """
    Put every thread of ``procs`` (Popen objects) under SCHED_FIFO at ``priority``.

    Needs CAP_SYS_NICE (root); raises LaunchError otherwise. Benchmark use only: on a
    shared machine it lets the loop preempt everything else.
    """
    for proc in procs:
        try:
            for tid in os.listdir(f'/proc/{proc.pid}/task'):
                os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
        except PermissionError:
            raise LaunchError('SCHED_FIFO needs CAP_SYS_NICE (run as root)') from None
        except (FileNotFoundError, ProcessLookupError):
            pass


def check_writable(directory, flag='--out'):
    """
    Raise LaunchError unless a file can be created in ``directory`` (created if missing).

    Tries for real (a probe file) rather than ``os.access``, which says yes to root even
    where the kernel refuses (``/proc``) and knows nothing of full disks. ``flag`` is the
    option the message tells the user to change.
    """
    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix='.write_probe_', dir=directory)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise LaunchError(f'output directory {directory} is not writable '
                          f'({exc.strerror or exc}); choose another {flag}') from None


def check_output_file(path, flag='--json'):
    """
    Raise a one-line `UserError` unless the file ``path`` can be written.

    Its directory is created if missing and a probe file written there (`check_writable`);
    ``path`` must not be a directory. The command line and the benchmarks check their
    output files with it before a run, not after it.
    """
    path = Path(path)
    if path.is_dir():
        raise UserError(f'{flag} {str(path)!r} is a directory; give a file name')
    try:
        check_writable(path.parent, flag)
    except LaunchError as exc:
        raise UserError(f'cannot write {flag} {str(path)!r}: {exc}') from None


def remove_bag(path):
    """Remove a previous bag directory (only if it looks like one)."""
    path = Path(path)
    if not path.exists():
        return
    if path.is_dir() and ((path / 'metadata.yaml').exists() or any(path.glob('*.mcap'))):
        shutil.rmtree(path)
        return
    raise LaunchError(f'{path} exists and is not a bag directory; not removing it')
