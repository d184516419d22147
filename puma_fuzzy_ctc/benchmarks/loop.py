"""
``puma-fuzzy-ctc bench loop``: the ROS 2 control loop at 1 kHz, beside a bare rclpy pair.

One benchmark run measures, on the same machine under the same load (each run gives the
load average at its start and ``cpu_steal_share``, the percent of CPU time the hypervisor
gave to other guests while it ran, from ``/proc/stat``: what a virtual machine's figures
cannot be read without):

* the bare pair (`puma_fuzzy_ctc.benchmarks.bare_pair`): what a 1 kHz publisher and an echo
  cost when they do nothing but talk;
* the whole graph in realtime with the recorder (``--echo``: and an echo node beside the
  controller, `puma_fuzzy_ctc.benchmarks.echo`), default settings (``thread_priority`` 50:
  SCHED_FIFO where permitted), and the same run with normal scheduling
  (``thread_priority`` 0); each bag is checked for stamp gaps and fresh steps
  (`puma_fuzzy_ctc.benchmarks.loop_record`);
* a lockstep run (one step per round trip);
* optionally (``--load N``) the same realtime runs and the pair again with N busy-looping
  processes beside them (reported, not gated);
* optionally (``--burst-load S [S ...]``) the FIFO pair, the default run and the pair
  again under a burst load taking S % of every CPU above our priorities
  (`puma_fuzzy_ctc.benchmarks.burst`; issue 25's degradation bound is reported);
* optionally (``--idle-spin N``) the default run and the FIFO pair again with N busy loops
  under SCHED_IDLE, which run only when nothing else wants a CPU: they keep the (virtual)
  CPUs from halting, so a wake-up does not wait for an idle CPU to come back (what
  ``idle=poll`` does in a kernel; reported, not gated; docs/benchmarks.md).

It reports issue 12's ratios: plant CPU per simulated second / the bare publisher's,
controller CPU / the bare echo's, controller round trip p50 / the pair's, lockstep step
time p50 / the pair's round trip p50 (the ratios use the normal-scheduling run, like the
pair's; the default run's ratios are taken against the pair run again under the same
SCHED_FIFO priority, ``pair_fifo``). The realtime figures are compared with the pair whose
publisher takes the answers in its timer (as the plant's tick takes its commands, the
round trip ending at DDS's receipt); the lockstep step with the pair run a third time with
the answers in a subscription callback (``pair_callback``, normal scheduling: as the
lockstep plant gets its commands, and as lockstep runs by default). The pair's
``fresh_share`` (ticks on time that took the answer to the state before them) is the
floor the plant's fresh share can be read against. Each of the three graph runs the
ratios use (normal, default, lockstep) runs between two runs of its pair, and the ratio
divides by their mean: the host's speed drifts by more than the goals' margins within
minutes (docs/benchmarks.md, fourth round).
Also ``python -m puma_fuzzy_ctc.benchmarks.loop [--duration S] [--out MD]``.
"""

import math
import os
import sys
import tempfile
from pathlib import Path
from types import SimpleNamespace

from puma_fuzzy_ctc.benchmarks.engines import engine_runs, engine_targets
from puma_fuzzy_ctc.benchmarks.load import Background, cpu_times, steal_share
from puma_fuzzy_ctc.benchmarks.loop_report import main, markdown
from puma_fuzzy_ctc.machine import machine_details
from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, PLANT_STATUS

__all__ = ['run', 'main', 'markdown', 'target_met', 'bracket', 'TARGETS',
           'RATIO_TARGETS', 'PAIR_FIGURES']

#: name -> (target, unit, sense) of the default-settings realtime run (issue 12).
TARGETS = {
    'stamp_gaps': (0, '', 'max'),
    'fresh_share': (99.5, '%', 'min'),
}

#: ratio -> target (at most), issue 12.
RATIO_TARGETS = {
    'plant_cpu_over_bare_publisher': 1.2,
    'controller_cpu_over_bare_echo': 1.3,
    'controller_rtt_p50_over_bare': 1.15,
    'lockstep_step_p50_over_bare_rtt_p50': 1.25,
}


class _Steal:
    """The steal share while the block runs (``.share``, %; `load.steal_share`)."""

    def __enter__(self):
        self.share, self._t0 = float('nan'), cpu_times()
        return self

    def __exit__(self, *exc):
        self.share = round(steal_share(self._t0, cpu_times()), 3)


def _load():
    try:
        return round(os.getloadavg()[0], 2)
    except OSError:
        return None


def _f(values, key):
    try:
        return float(values[key])
    except (KeyError, ValueError):
        return float('nan')


def _realtime(tmp, duration, domain_id, priority, tag, echo=False, engine='closed_form',
              viewer_port=None):
    """One realtime run with the recorder (and the echo); the nodes' figures and the bag's."""
    from puma_fuzzy_ctc.benchmarks.echo import ECHO_TOPIC
    from puma_fuzzy_ctc.benchmarks.loop_record import record_figures
    from puma_fuzzy_ctc.benchmarks.viewer_client import viewer_figures, viewer_for
    from puma_fuzzy_ctc.control.reference import load_scenario
    from puma_fuzzy_ctc.graph.launcher import NodeSpec, run_graph
    scenario = load_scenario('ramp', duration=duration)
    extra, plant_parameters = [], {}
    if echo:  # a reader more for the plant and a reply more to take: off by default
        extra = [NodeSpec('echo', [sys.executable, '-m', 'puma_fuzzy_ctc.benchmarks.echo'],
                          {'executor': 'events'}, subscribes_states=True)]
        plant_parameters = {'probe_topic': ECHO_TOPIC}
    plant_parameters.update({} if engine == 'closed_form' else {'engine': engine})
    load0 = _load()
    with _Steal() as steal, viewer_for(viewer_port, extra) as viewer:
        out = _retry(lambda attempt: run_graph(
            Path(tmp) / f'rt_{tag}_{attempt}', 'lyapunov', scenario, duration, 'realtime',
            domain_id=domain_id, extra_nodes=extra, fifo_priority=priority,
            plant_parameters=plant_parameters))
    plant = out.diagnostics.get(PLANT_STATUS, {})
    ctrl = out.diagnostics.get(CONTROLLER_STATUS, {})
    sim = _f(plant, 'sim_time_s')
    per_sim = out.wall_time / sim if sim else float('nan')
    fig = {
        'loadavg_1min': load0,
        'cpu_steal_share': steal.share,
        'realtime': plant.get('realtime', ''),
        'fresh_share': 100.0 * _f(plant, 'fresh_share'),
        'fresh_by_deadline_share': 100.0 * _f(plant, 'fresh_by_deadline_share'),
        'plant_steps': _f(plant, 'steps'),
        'plant_cycles': _f(plant, 'cycles'),
        'plant_overruns': _f(plant, 'overruns'),
        'plant_late_steps': _f(plant, 'late_steps'),
        'plant_holds': _f(plant, 'holds'),
        'plant_period_p50': _f(plant, 'period_p50_ms'),
        'plant_period_p99': _f(plant, 'period_p99_ms'),
        'plant_period_max': _f(plant, 'period_max_ms'),
        'plant_publish_p99': _f(plant, 'publish_p99_ms'),
        'plant_publish_max': _f(plant, 'publish_max_ms'),
        'controller_compute_p99': _f(ctrl, 'compute_p99_us'),
        'controller_compute_cpu_p99': _f(ctrl, 'compute_cpu_p99_us'),
        'rtt_controller_p50': _f(plant, 'rtt_p50_ms'),
        'rtt_controller_p99': _f(plant, 'rtt_p99_ms'),
        'rtt_echo_p50': _f(plant, 'probe_rtt_p50_ms'),
        'rtt_echo_p99': _f(plant, 'probe_rtt_p99_ms'),
        'wall_s': out.wall_time, 'sim_s': sim,
        **{f'cpu_{n}': 100.0 * share for n, share in sorted(out.cpu_share.items())},
        # CPU seconds per simulated second (1000 states)
        **{f'cpu_per_sim_s_{n}': share * per_sim for n, share in sorted(out.cpu_share.items())
           if n != 'machine_total'},
    }
    fig.update(record_figures(out.bag, steps=int(round(sim / 1e-3)) if sim else None))
    fig.update(viewer_figures(viewer))
    return fig


#: ``--foxglove PORT``: the default run once more with the live view and a subscribed
#: viewer, right after the default run (the two compared in ``viewer``).
_FOXGLOVE_PORT = [None]


def _retry(start, attempts=3):
    """Return ``start(attempt)``; a run stopped by another graph joining its domain is re-run."""
    from puma_fuzzy_ctc.errors import LaunchError
    for attempt in range(attempts):
        try:
            return start(attempt)
        except LaunchError as exc:
            if 'joined ROS domain' not in str(exc) or attempt == attempts - 1:
                raise
            print(f'bench loop: {exc}; running it again in another domain', file=sys.stderr)


def _lockstep(tmp, duration, domain_id):
    from puma_fuzzy_ctc.control.reference import load_scenario
    from puma_fuzzy_ctc.graph.launcher import run_graph
    scenario = load_scenario('step', duration=duration)
    load0 = _load()
    with _Steal() as steal:
        out = _retry(lambda attempt: run_graph(Path(tmp) / f'lockstep_{attempt}', 'lyapunov',
                                               scenario, duration, 'lockstep',
                                               domain_id=domain_id))
    plant = out.diagnostics.get(PLANT_STATUS, {})
    wall = _f(plant, 'wall_time_s')
    return {'loadavg_1min': load0, 'cpu_steal_share': steal.share,
            'lockstep_sim_s_per_wall_s': _f(plant, 'sim_time_s') / wall if wall else
            float('nan'),
            'lockstep_step_p50': _f(plant, 'lockstep_step_p50_ms'),
            'lockstep_step_p99': _f(plant, 'lockstep_step_p99_ms'),
            'lockstep_wait_p50': _f(plant, 'lockstep_wait_p50_ms'),
            'lockstep_wait_p99': _f(plant, 'lockstep_wait_p99_ms'),
            'lockstep_timeouts': _f(plant, 'lockstep_timeouts')}


def _pair(duration, domain_id, priority=0, answers='taken'):
    from puma_fuzzy_ctc.benchmarks.bare_pair import run_pair
    load0 = _load()
    with _Steal() as steal:
        figures = run_pair(duration, domain_id=domain_id, priority=priority, answers=answers)
    return {'loadavg_1min': load0, 'cpu_steal_share': steal.share, **figures}


#: The pair's figures the ratios divide by.
PAIR_FIGURES = ('publisher_cpu_per_sim_s', 'echo_cpu_per_sim_s', 'rtt_p50_ms')


def bracket(before, after):
    """Return the mean of two pair runs' `PAIR_FIGURES` (the runs before and after a graph run)."""
    return {k: (before[k] + after[k]) / 2 for k in PAIR_FIGURES}


def _ratios(pair, rt, lock, pair_callback):
    """
    Return the issue's ratios.

    The realtime run against ``pair`` (answers taken in the timer, as the plant's tick
    takes its commands), lockstep against ``pair_callback`` (answers in a subscription
    callback, as the lockstep plant gets its commands).
    """
    def div(a, b):
        return a / b if b and b == b else float('nan')
    return {
        'plant_cpu_over_bare_publisher': div(rt['cpu_per_sim_s_plant'],
                                             pair['publisher_cpu_per_sim_s']),
        'controller_cpu_over_bare_echo': div(rt['cpu_per_sim_s_controller'],
                                             pair['echo_cpu_per_sim_s']),
        'controller_rtt_p50_over_bare': div(rt['rtt_controller_p50'], pair['rtt_p50_ms']),
        'lockstep_step_p50_over_bare_rtt_p50': div(lock['lockstep_step_p50'],
                                                   pair_callback['rtt_p50_ms']),
    }


def target_met(value, target, sense):
    """
    Return whether ``value`` meets ``target``: at least it (``sense`` min) or at most it (max).

    A value that is not a number (NaN: no data, e.g. a bag with no states) never meets it.
    """
    value = float(value)
    if math.isnan(value):
        return False
    return value >= target if sense == 'min' else value <= target


def _settings(args):
    """Return the run's settings from ``args`` (argparse, or any object with them)."""
    duration = float(getattr(args, 'duration', None) or 30.0)
    return SimpleNamespace(
        duration=duration,
        pair_s=float(getattr(args, 'pair_duration', None) or min(duration, 10.0)),
        lock_s=float(getattr(args, 'lockstep_duration', None) or min(duration, 5.0)),
        load_n=int(getattr(args, 'load', 0) or 0),
        spin_n=int(getattr(args, 'idle_spin', 0) or 0),
        priority=int(getattr(args, 'priority', 50)),
        echo=bool(getattr(args, 'echo', False)),
        shares=list(getattr(args, 'burst_load', None) or []),
        pair_dom=150 + os.getpid() % 80, args=args)


def _quiet_runs(tmp, s, runs):
    """Run the gated runs, each graph run between two runs of its pair (the ratios' mean)."""
    # a host that speeds up or slows down meanwhile moves both sides alike; the graph
    # runs take domain None: run_graph probes for a free one
    runs['pair'] = _pair(s.pair_s, s.pair_dom)
    runs['realtime_no_priority'] = _realtime(tmp, s.duration, None, 0, 'normal', s.echo)
    runs['pair_after'] = _pair(s.pair_s, s.pair_dom)
    if s.priority > 0:  # the floor of the default run: the pair under the same FIFO
        runs['pair_fifo'] = _pair(s.pair_s, s.pair_dom, s.priority)
    runs['realtime_default'] = _realtime(tmp, s.duration, None, s.priority, 'default',
                                         s.echo)
    if _FOXGLOVE_PORT[0]:
        runs['realtime_default_viewer'] = _realtime(tmp, s.duration, None, s.priority,
                                                    'default_viewer', s.echo,
                                                    viewer_port=_FOXGLOVE_PORT[0])
    if s.priority > 0:
        runs['pair_fifo_after'] = _pair(s.pair_s, s.pair_dom, s.priority)
    runs.update(engine_runs(s.args, lambda e: _realtime(tmp, s.duration, None, s.priority,
                                                        f'default_{e}', s.echo, e)))
    # lockstep's floor: the answers through a callback, normal scheduling (as lockstep)
    runs['pair_callback'] = _pair(s.pair_s, s.pair_dom, 0, 'callback')
    runs['lockstep'] = _lockstep(tmp, s.lock_s, None)
    runs['pair_callback_after'] = _pair(s.pair_s, s.pair_dom, 0, 'callback')


def _loaded_runs(tmp, s, runs):
    """Run the reported runs beside busy loops, SCHED_IDLE loops and burst loads."""
    if s.load_n:
        with Background(s.load_n):
            runs['pair_loaded'] = _pair(s.pair_s, s.pair_dom)
            runs['realtime_default_loaded'] = _realtime(
                tmp, s.duration, None, s.priority, 'default_loaded', s.echo)
            runs['realtime_no_priority_loaded'] = _realtime(
                tmp, s.duration, None, 0, 'normal_loaded', s.echo)
    if s.spin_n:
        with Background(s.spin_n, idle=True):
            if s.priority > 0:
                runs['pair_fifo_idle_spin'] = _pair(s.pair_s, s.pair_dom, s.priority)
            runs['realtime_default_idle_spin'] = _realtime(
                tmp, s.duration, None, s.priority, 'default_idle_spin', s.echo)
    if s.shares:
        from puma_fuzzy_ctc.benchmarks.burst import burst_runs
        runs.update(burst_runs(
            s.shares, lambda: _pair(s.pair_s, s.pair_dom, s.priority),
            lambda tag: _realtime(tmp, s.duration, None, s.priority, tag, s.echo)))


def _all_ratios(runs, s):
    pair = bracket(runs['pair'], runs['pair_after'])
    callback = bracket(runs['pair_callback'], runs['pair_callback_after'])
    fifo = (bracket(runs['pair_fifo'], runs['pair_fifo_after']) if 'pair_fifo' in runs
            else pair)
    ratios = {'quiet': _ratios(pair, runs['realtime_no_priority'], runs['lockstep'],
                               callback)}
    ratios['quiet_default_priority'] = _ratios(fifo, runs['realtime_default'],
                                               runs['lockstep'], callback)
    if s.load_n:
        ratios['loaded'] = _ratios(runs['pair_loaded'], runs['realtime_no_priority_loaded'],
                                   runs['lockstep'], callback)
    return ratios


def _targets(figures, ratios, degradation, runs):
    targets = {}
    for key, (target, unit, sense) in TARGETS.items():
        value = figures[key]
        if key == 'fresh_share':  # the plant's count, unless the bag's (an upper bound) is lower
            value = min(value, figures['bag_fresh_share'])
        targets[key] = {'value': value, 'target': target, 'unit': unit, 'sense': sense,
                        'met': target_met(value, target, sense)}
    for key, target in RATIO_TARGETS.items():
        value = ratios['quiet'][key]
        targets[key] = {'value': value, 'target': target, 'unit': 'x', 'sense': 'max',
                        'met': target_met(value, target, 'max')}
    targets.update(engine_targets(runs, target_met))
    for tag, d in degradation.items():
        targets[f'missed_share_{tag}'] = {'value': d['missed_run'], 'target': d['bound'],
                                          'unit': 'points', 'sense': 'max', 'met': d['met']}
    return targets


def _viewer_effect(runs):
    """Return the viewer run against the default run of the same bench run, or {}."""
    if 'realtime_default_viewer' not in runs:
        return {}
    off, on = runs['realtime_default'], runs['realtime_default_viewer']
    fresh = {k: min(r['fresh_share'], r['bag_fresh_share'])
             for k, r in (('off', off), ('on', on))}

    def ratio(key):
        return on[key] / off[key] if off.get(key) else float('nan')
    return {'fresh_share_off': fresh['off'], 'fresh_share_on': fresh['on'],
            'plant_cpu_ratio': ratio('cpu_per_sim_s_plant'),
            'controller_cpu_ratio': ratio('cpu_per_sim_s_controller'),
            'rtt_p50_ratio': ratio('rtt_controller_p50'),
            'stamp_gaps_on': on.get('stamp_gaps'),
            'viewer_messages': on.get('viewer_messages')}


def run(args):
    """Run the loop benchmark; return machine, figures, targets, ratios and every run."""
    s = _settings(args)
    _FOXGLOVE_PORT[0] = getattr(args, 'foxglove', None)
    info = machine_details()
    runs = {}
    with tempfile.TemporaryDirectory(prefix='bench_loop_') as tmp:
        _quiet_runs(tmp, s, runs)
        _loaded_runs(tmp, s, runs)
    ratios = _all_ratios(runs, s)
    figures = dict(runs['realtime_default'])
    figures.update(ratios['quiet'])
    degradation = {}
    if s.shares:
        from puma_fuzzy_ctc.benchmarks.burst import degradation as _degradation
        degradation = _degradation(runs, s.shares)
    viewer = _viewer_effect(runs)
    return {'machine': info, 'figures': figures, 'viewer': viewer,
            'targets': _targets(figures, ratios, degradation, runs), 'ratios': ratios,
            'runs': runs, 'degradation': degradation,
            'settings': {'realtime_duration_s': s.duration, 'pair_duration_s': s.pair_s,
                         'lockstep_duration_s': s.lock_s,
                         'background_load_processes': s.load_n,
                         'idle_spin_processes': s.spin_n, 'burst_load_shares': s.shares,
                         'thread_priority_default_run': s.priority, 'mode': 'lyapunov',
                         'scenario_realtime': 'ramp', 'scenario_lockstep': 'step',
                         'recorder': True, 'echo': s.echo, 'loadavg_1min_at_end': _load(),
                         'foxglove_view_port': _FOXGLOVE_PORT[0],
                         'engine_extra_run': getattr(args, 'engine', 'closed_form')}}


if __name__ == '__main__':
    sys.exit(main())
