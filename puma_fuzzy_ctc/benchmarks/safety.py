"""
``puma-fuzzy-ctc bench safety``: how late the safe reactions come, in the nodes' own clocks.

The tests check that each safe reaction happens, in the right order, and never before its
deadline; how long after the deadline it comes depends on the host (issue 25 item 2), so it
is measured here, repeatedly, on a running loop (plant realtime at SCHED_FIFO as by default,
controller pd, a reference holding the arm):

- **command timeout -> brake and hold** (the plant's drive): the controller is stopped
  (SIGSTOP, so it can resume) until the plant reports a new hold onset; the plant reports
  the age of the last command at that tick in its own clock (``hold_onset_age_ms``), and
  the latency is that age less ``command_timeout``. The controller is then continued and
  the loop must close again (fresh steps) before the next cycle.
- **state timeout -> stale hold** (the controller): the plant is stopped until the
  controller reports a new stale event, and the latency is the age of the last good state
  when it sent the hold, in the controller's own clock, less ``state_timeout``
  (``stale_hold_after_ms``; the controller checks every 5 ms).

Each latency is given as median, p99 and max over the cycles, with the steal share of the
window (``/proc/stat``) and the settings; ``--burst-load`` style loads are made with
``puma-fuzzy-ctc load --share S -- puma-fuzzy-ctc bench safety``.
"""

import os
import signal
import statistics
import tempfile
import time

__all__ = ['run', 'summary']

_Q0 = (0.0, 0.4, -0.3)
_COMMAND_TIMEOUT = 0.02   # s, the package's default (config/puma_fuzzy_ctc.yaml)
_STATE_TIMEOUT = 0.1      # s, set here (the default is longer)


def summary(samples):
    """Return ``{'n', 'median', 'p99', 'max'}`` of ``samples`` (ms), NaN when empty."""
    nan = float('nan')
    if not samples:
        return {'n': 0, 'median': nan, 'p99': nan, 'max': nan}
    ordered = sorted(samples)
    k = min(len(ordered) - 1, int(round(0.99 * (len(ordered) - 1))))
    return {'n': len(ordered), 'median': round(statistics.median(ordered), 3),
            'p99': round(ordered[k], 3), 'max': round(ordered[-1], 3)}


def _graph(tmp, domain_id):
    from puma_fuzzy_ctc.graph.launcher import Graph, NodeSpec, executable_command
    plant = {'clock': 'realtime', 'initial_position': list(_Q0), 'autostart': True,
             'start_min_subscribers': 1, 'diagnostics_rate_hz': 50.0,
             'command_timeout': _COMMAND_TIMEOUT}
    ctrl = {'mode': 'pd', 'diagnostics_rate_hz': 50.0, 'state_timeout': _STATE_TIMEOUT}
    ref = {'scenario': '', 'kind': 'step', 'start': list(_Q0), 'target': list(_Q0)}
    specs = [NodeSpec('reference', executable_command('reference'), ref),
             NodeSpec('controller', executable_command('controller'), ctrl),
             NodeSpec('plant', executable_command('plant'), plant)]
    return Graph(specs, domain_id, tmp)


def _count(graph, status, key):
    try:
        return float(graph.diagnostics.get(status, {}).get(key, 0))
    except ValueError:
        return 0.0


def _stopped(graph, name, status, key, timeout=30.0):
    """SIGSTOP ``name`` until ``status`` reports ``key`` one higher; SIGCONT; return it."""
    before = _count(graph, status, key)
    pid = graph.procs[name].pid
    os.kill(pid, signal.SIGSTOP)
    try:
        graph.wait_figure(status, key, before + 1, timeout)
    finally:
        os.kill(pid, signal.SIGCONT)
    return dict(graph.diagnostics.get(status, {}))


def _closed_again(graph, fresh_steps=200, timeout=30.0):
    from puma_fuzzy_ctc.wire import PLANT_STATUS
    graph.wait_figure(PLANT_STATUS, 'fresh', _count(graph, PLANT_STATUS, 'fresh')
                      + fresh_steps, timeout)


def _cycles(graph, cycles):
    from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, PLANT_STATUS
    brake, stale = [], []
    for _ in range(cycles):
        fig = _stopped(graph, 'controller', PLANT_STATUS, 'hold_onsets')
        brake.append(float(fig['hold_onset_age_ms']) - 1e3 * _COMMAND_TIMEOUT)
        _closed_again(graph)
        fig = _stopped(graph, 'plant', CONTROLLER_STATUS, 'stale_events')
        if 'stale_hold_after_ms' in fig:
            stale.append(float(fig['stale_hold_after_ms']) - 1e3 * _STATE_TIMEOUT)
        _closed_again(graph)
    return brake, stale


def run(args):
    """Run the safety deadlines benchmark; return machine, figures and settings."""
    from puma_fuzzy_ctc.benchmarks.load import cpu_times, steal_share
    from puma_fuzzy_ctc.machine import machine_details
    from puma_fuzzy_ctc.wire import PLANT_STATUS
    cycles = int(getattr(args, 'repeat', None) or 7) * 3
    domain_id = 150 + os.getpid() % 50
    with tempfile.TemporaryDirectory(prefix='bench_safety_') as tmp:
        graph = _graph(tmp, domain_id)
        try:
            graph.start()
            graph.wait_connected(60.0)
            graph.wait_figure(PLANT_STATUS, 'fresh', 500, 60.0)
            cpu0, t0 = cpu_times(), time.monotonic()
            brake, stale = _cycles(graph, cycles)
            steal, wall = steal_share(cpu0, cpu_times()), time.monotonic() - t0
        finally:
            graph.stop(grace=5.0, term_wait=2.0, drain=0.0)
    figures = {f'brake_latency_{k}_ms' if k != 'n' else 'brake_cycles': v
               for k, v in summary(brake).items()}
    figures.update({f'stale_hold_latency_{k}_ms' if k != 'n' else 'stale_cycles': v
                    for k, v in summary(stale).items()})
    figures['cpu_steal_share'] = round(steal, 3)
    figures['window_s'] = round(wall, 1)
    return {'machine': machine_details(), 'figures': figures,
            'settings': {'cycles': cycles, 'command_timeout_s': _COMMAND_TIMEOUT,
                         'state_timeout_s': _STATE_TIMEOUT, 'mode': 'pd',
                         'plant_clock': 'realtime', 'thread_priority': 'default (50)',
                         'fault': 'SIGSTOP until the reaction is reported, then SIGCONT',
                         'domain_id': domain_id},
            'samples_ms': {'brake': brake, 'stale_hold': stale}}
