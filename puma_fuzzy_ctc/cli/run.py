"""
``puma-fuzzy-ctc run``: run the ROS 2 graph on a scenario, record a bag, report errors.

Starts the four nodes (plant, controller, reference, recorder) as separate processes on
this host, in a ROS domain no other graph uses (``--domain-id``, else ``ROS_DOMAIN_ID``,
else a free one found by probing; printed with the namespace), runs the scenario, stops
them, then reads the bag and prints the per-joint error table and writes a plot next to
the bag. A process other than the plant or the recorder that dies during the run is a
fault: the plant holds the arm until the run's end, the fault is printed and the exit
code is 1. SIGTERM (like Ctrl-C) stops every process before the command exits.
"""

import signal
import sys

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.graph.domain import MAX_DOMAIN_ID
from puma_fuzzy_ctc.wire import PLANT_STATUS

__all__ = ['add_parser', 'bag_name', 'fresh_path']


class _Terminated(Exception):
    """SIGTERM arrived: the run is stopped like an interrupted one."""


def _on_sigterm(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # one is enough: the stop is under way
    raise _Terminated()


def add_parser(sub):
    p = sub.add_parser('run', help='run the ROS 2 graph on a scenario and record a bag',
                       description='Start plant, controller, reference and recorder as '
                                   'separate ROS 2 processes (a domain of their own, '
                                   'localhost discovery), run a scenario, write a rosbag2 '
                                   'MCAP bag under --out, print the per-joint errors read '
                                   'from the bag and write a plot next to it.')
    p.add_argument('--mode', default='lyapunov', choices=('pd', 'flc', 'lyapunov'),
                   help='control law (default lyapunov)')
    p.add_argument('--scenario', default='step',
                   help='scenario name in config/scenarios.yaml (default step)')
    p.add_argument('--duration', type=float, default=None,
                   help='simulated seconds (default: the scenario\'s duration)')
    p.add_argument('--out', default='results/run',
                   help='output directory (default results/run)')
    p.add_argument('--clock', default='realtime', choices=('realtime', 'lockstep'),
                   help='realtime: the plant runs on its own 1 kHz wall clock; lockstep: '
                        'one step per command, deterministic (default realtime)')
    p.add_argument('--force', action='store_true',
                   help='overwrite the bag of the same name (default: pick a fresh name)')
    p.add_argument('--name', default='',
                   help='bag directory name (default <scenario>_<mode>_<clock>)')
    p.add_argument('--params-file', default='',
                   help='ROS params file for all nodes (default config/puma_fuzzy_ctc.yaml)')
    p.add_argument('--domain-id', type=int, default=None,
                   help=f'ROS domain id 0..{MAX_DOMAIN_ID}; another graph there is an '
                        'error (default: $ROS_DOMAIN_ID if set, else a free domain in '
                        '1..100 found by probing)')
    p.add_argument('--namespace', default='/',
                   help='namespace of every node, e.g. /arm1 (default the root)')
    p.add_argument('--thread-priority', type=int, default=None, metavar='N',
                   help='SCHED_FIFO priority 1..99 of the plant\'s and the controller\'s '
                        'threads, 0 for normal scheduling (default: the params file\'s, '
                        '50; where not permitted, one warning and normal scheduling)')
    p.add_argument('--foxglove', type=int, nargs='?', const=8765, default=None,
                   metavar='PORT',
                   help='serve a live view for Foxglove on ws://127.0.0.1:PORT (default port '
                        '8765) while the run lasts: the foxglove_view node, 50 Hz per loop '
                        'topic, off the 1 kHz path (docs/foxglove.md)')
    p.add_argument('--connect-timeout', type=float, default=60.0,
                   help='seconds to wait for the graph to connect (default 60)')
    p.set_defaults(func=_run)


def bag_name(scenario, mode, clock):
    """Return the default bag directory name of a run."""
    return f'{scenario}_{mode}_{clock}'


def fresh_path(path):
    """``path`` if free, else ``path-2``, ``path-3``, ... (the first that is free)."""
    from pathlib import Path
    path = Path(path)
    if not path.exists():
        return path
    k = 2
    while (path.parent / f'{path.name}-{k}').exists():
        k += 1
    return path.parent / f'{path.name}-{k}'


def missing_states_warning(in_bag, steps, clock, thread_priority):
    """
    Return a warning if the bag holds fewer states than the plant published, else None.

    ``steps`` is the plant's reported step count (a number or its text; None: unknown); the
    plant publishes its initial state and one per step.
    """
    try:
        published = int(float(steps)) + 1
    except (TypeError, ValueError):
        return None
    if in_bag >= published:
        return None
    if clock == 'lockstep' and thread_priority:
        why = ('lockstep under --thread-priority outruns the recorder (normal scheduling): '
               'leave the option out for a complete bag (docs/ros.md)')
    else:
        why = ("the recorder fell behind; its losses per topic are in the bag's "
               'custom_data (docs/bags.md)')
    return (f'the bag has {in_bag} of the {published} states the plant published '
            f'({published - in_bag} missing): {why}')


def _run(args):
    scenario, domain, namespace, bag = _prepare(args)
    print(f'running {args.mode} on {scenario.name} for {scenario.duration:g} s '
          f'({args.clock}); bag {bag}', flush=True)
    outcome = _launch(args, scenario, domain, namespace, bag)
    if isinstance(outcome, int):
        return outcome
    _report(args, scenario, bag, outcome)
    for fault in outcome.faults:
        print(f'fault: {fault}', file=sys.stderr)
    return 1 if outcome.faults else 0


def _prepare(args):
    """Check every option before any process starts; return scenario, domain, ns, bag."""
    from pathlib import Path

    from puma_fuzzy_ctc.control.reference import load_scenario
    from puma_fuzzy_ctc.graph.domain import check_namespace, requested_domain
    from puma_fuzzy_ctc.graph.launcher import (LaunchError, check_writable,
                                               foxglove_view_spec, remove_bag)
    from puma_fuzzy_ctc.graph.params_file import check_params_file

    scenario = load_scenario(args.scenario, duration=args.duration)
    domain = requested_domain(args.domain_id)
    namespace = check_namespace(args.namespace)
    if args.thread_priority is not None and not 0 <= args.thread_priority <= 99:
        raise UserError(f'--thread-priority must be within 0..99 (0: normal scheduling); '
                        f'got {args.thread_priority}')
    out = Path(args.out)
    try:
        check_writable(out)  # before any process starts or anything is printed
        if args.params_file:
            check_params_file(args.params_file)
        if args.foxglove is not None:   # a taken port fails here, not in the view's log
            foxglove_view_spec(args.foxglove)
    except LaunchError as exc:
        raise UserError(str(exc)) from None
    bag = out / (args.name or bag_name(scenario.name, args.mode, args.clock))
    if bag.exists():
        if args.force:
            remove_bag(bag)
        else:
            fresh = fresh_path(bag)
            print(f'{bag} exists; writing {fresh.name} instead (--force overwrites)')
            bag = fresh
    return scenario, domain, namespace, bag


def _launch(args, scenario, domain, namespace, bag):
    """Run the graph; return its `RunOutcome`, or the exit code after a SIGTERM."""
    from puma_fuzzy_ctc.graph.launcher import LaunchError, foxglove_view_spec, run_graph

    domain_id, source = domain
    extra = [] if args.foxglove is None else [foxglove_view_spec(args.foxglove)]
    if extra:
        print(f'live view: ws://127.0.0.1:{args.foxglove} (Foxglove: open connection; '
              'layout config/foxglove/puma_fuzzy_ctc.json)', flush=True)
    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        return run_graph(bag, args.mode, scenario, scenario.duration, args.clock,
                         domain_id=domain_id, domain_source=source, namespace=namespace,
                         extra_nodes=extra, params_file=args.params_file or None,
                         connect_timeout=args.connect_timeout,
                         fifo_priority=args.thread_priority,
                         announce=lambda text: print(text, flush=True))
    except LaunchError as exc:
        raise UserError(str(exc)) from None
    except _Terminated:
        print('puma-fuzzy-ctc run: terminated (SIGTERM): every process of the run was '
              f'stopped; the bag so far is {bag}', file=sys.stderr)
        return 128 + signal.SIGTERM
    finally:
        signal.signal(signal.SIGTERM, previous)


def _report(args, scenario, bag, outcome):
    """Read the bag back: the error table, the run's figures, warnings and the plot."""
    import numpy as np

    from puma_fuzzy_ctc.bags import read_run
    from puma_fuzzy_ctc.evaluation.metrics import format_metrics_table, tracking_metrics

    run = read_run(bag, require=('joint_states', 'reference'))
    q_ref = run.reference.sample(run.t)[0]
    keep = run.t >= 0
    met = tracking_metrics(run.t[keep], run.q[keep], q_ref[keep],
                           tau=run.effort[keep] if not np.isnan(run.effort).any() else None,
                           kind=scenario.kind, start=scenario.q0,
                           target=scenario.reference.positions[-1])
    label = f'{args.mode} ({args.clock})'
    names = ('iae', 'itae', 'rms', 'peak', 'final') + (
        ('overshoot', 'settling_time') if scenario.kind == 'step' else ())
    print(format_metrics_table({label: met}, metrics=names))
    plant = outcome.diagnostics.get(PLANT_STATUS, {})
    # a lockstep step always waits for its command: the fresh share is a realtime figure
    timing = (f'lockstep timeouts {plant.get("lockstep_timeouts", "?")}'
              if args.clock == 'lockstep' else
              f'fresh share {plant.get("fresh_share", "?")}, late ticks '
              f'{plant.get("overruns", "?")}')
    print(f'states {run.t.size}, commands {run.commands.shape[0]}, simulated '
          f'{outcome.sim_time:.3f} s in {outcome.wall_time:.2f} s wall; plant: '
          f'holds {plant.get("holds", "?")}, {timing}; scheduling '
          f'{plant.get("realtime", "?")}')
    for w in run.warnings:
        print(f'warning: {w}')
    short = missing_states_warning(run.t.size, plant.get('steps'), args.clock,
                                   args.thread_priority)
    if short:
        print(f'warning: {short}')
    png = bag.parent / f'{bag.name}.png'
    _plot(png, run, q_ref, f'{scenario.name}: {label}, ROS graph')
    print(f'bag: {bag}\nplot: {png}\nlogs: {outcome.log_dir}')


def _plot(path, run, q_ref, title):
    from types import SimpleNamespace

    from puma_fuzzy_ctc.evaluation.plots import plot_run
    from puma_fuzzy_ctc.model.limits import TORQUE_LIMITS
    # the states' effort is the torque the drive applied (after its clamp at the limits)
    plot_run(path, {'run': SimpleNamespace(t=run.t, q=run.q, q_ref=q_ref, tau=run.effort)},
             title, TORQUE_LIMITS)
