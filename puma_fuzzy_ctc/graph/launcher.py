"""
Orchestration of a run: claim a domain, start the nodes, wait for the graph, stop them all.

Each node is a process, on this host, in a domain no other graph uses (`graph.domain`). The
launcher's rclpy node configures the managed nodes, waits until the run's endpoints match,
activates controller then plant, waits for the end, stops every process (plant first,
recorder last). A dead plant or recorder ends a run; any other death is a fault reported
at the end while the plant holds; a graph joining the domain stops it. OS side:
`puma_fuzzy_ctc.graph.processes`.
"""

import signal
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from puma_fuzzy_ctc.errors import LaunchError
from puma_fuzzy_ctc.graph.domain import check_namespace, claim_domain, free_domain_id
from puma_fuzzy_ctc.graph.monitor import GraphMonitor
from puma_fuzzy_ctc.graph.params_file import check_params_file
from puma_fuzzy_ctc.graph.processes import (busy_seconds, check_writable, cpu_seconds,
                                            executable_command, remove_bag, ros_environment,
                                            set_fifo_priority, spawn, stop_process,
                                            stop_processes, wait_until)
from puma_fuzzy_ctc.resources import config_path
from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, RECORDER_STATUS

__all__ = ['LaunchError', 'NodeSpec', 'Graph', 'RunOutcome', 'run_graph',
           'executable_command', 'free_domain_id', 'stop_process', 'ros_environment',
           'check_writable', 'remove_bag', 'NODE_ORDER', 'STOP_ORDER', 'CRITICAL',
           'foxglove_view_spec']

#: Start order: the recorder first so it sees everything; the plant last.
NODE_ORDER = ('recorder', 'reference', 'controller', 'plant')
#: Stop order: the plant first (no new states), the recorder last (it closes the bag).
STOP_ORDER = ('plant', 'controller', 'reference', 'recorder')
#: Processes whose death ends a run at once; any other's is a fault reported at the end.
CRITICAL = ('plant', 'recorder')


@dataclass
class NodeSpec:
    """A process of the run: its name, command line, and parameter overrides."""

    name: str
    command: list
    parameters: dict = field(default_factory=dict)
    subscribes_states: bool = False


def foxglove_view_spec(port):
    """
    Return the NodeSpec of the live view (``foxglove_view`` on 127.0.0.1:``port``).

    A one-line LaunchError if the port is taken, before any process starts. The view is no
    critical process: its death is a fault reported at the end, the run goes on.
    """
    import socket
    with socket.socket() as probe:
        try:
            probe.bind(('127.0.0.1', int(port)))
        except (OSError, OverflowError, ValueError) as exc:
            raise LaunchError(f'cannot serve the live view on 127.0.0.1:{port} ({exc}); '
                              'choose another port: --foxglove PORT') from None
    return NodeSpec('foxglove_view', executable_command('foxglove_view'), {'port': int(port)})


class Graph(GraphMonitor):
    """
    The processes of one run, and the launcher's node watching them (`GraphMonitor`).

    Parameters
    ----------
    nodes : list of NodeSpec
    domain_id : int
    log_dir : path
        Each process's output goes to ``<log_dir>/<name>.log``, beside its parameters.
    params_file : path, optional
        The common ROS params file (default: the package's ``config/puma_fuzzy_ctc.yaml``).
    namespace : str
    tolerate : sequence of str
        Processes whose death during the run is a fault in ``faults``, not an error.

    """

    def __init__(self, nodes, domain_id, log_dir, params_file=None, namespace='/',
                 tolerate=()):
        super().__init__(nodes, domain_id, check_namespace(namespace))
        self.log_dir = Path(log_dir)
        self.params_file = Path(params_file or config_path('puma_fuzzy_ctc.yaml'))
        self.tolerate = set(tolerate)
        self.env = ros_environment(self.domain_id)
        self.procs = {}
        self.faults = []
        self._dead = set()

    # -- processes ------------------------------------------------------------------------
    def start(self):
        """Start the monitor and every process (in the order of ``nodes``)."""
        self.start_monitor()
        return self.start_processes()

    def start_processes(self):
        """Start every process (in the order of ``nodes``)."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        for spec in self.nodes:
            cmd = list(spec.command) + ['--ros-args', '--params-file', str(self.params_file)]
            if self.namespace != '/':
                cmd += ['-r', f'__ns:={self.namespace}']
            if spec.parameters:
                override = self.log_dir / f'{spec.name}.params.yaml'
                override.write_text(yaml.safe_dump(
                    {f'/**/{spec.name}': {'ros__parameters': spec.parameters}},
                    sort_keys=False))
                cmd += ['--params-file', str(override)]
            self.procs[spec.name] = spawn(cmd, self.log_dir / f'{spec.name}.log', self.env)
        return self

    def log_tail(self, name, lines=5):
        """Return the last lines of a process's log (for error messages)."""
        path = self.log_dir / f'{name}.log'
        text = path.read_text(errors='replace') if path.exists() else ''
        return ' | '.join(text.strip().splitlines()[-lines:])

    def _death(self, name, proc):
        return f'{name} exited with code {proc.returncode} during the run: {self.log_tail(name)}'

    def check_alive(self):
        """Raise LaunchError if any process has exited."""
        for name, proc in self.procs.items():
            if proc.poll() is not None:
                raise LaunchError(self._death(name, proc))

    def _check_processes(self):
        """Raise for a dead process that is not tolerated; record the others as faults."""
        for name, proc in self.procs.items():
            if name in self._dead or proc.poll() is None:
                continue
            if name not in self.tolerate:
                raise LaunchError(self._death(name, proc))
            self._dead.add(name)
            t = self.plant_figures().get('sim_time_s', '?')
            self.faults.append(f'{name} exited with code {proc.returncode} at {t} s of '
                               f'simulated time; the plant went on with its safe reaction '
                               f'(log: {self.log_dir / (name + ".log")})')

    def stop(self, grace=10.0, term_wait=3.0, drain=1.0):
        """
        Stop every process (SIGINT, SIGTERM, SIGKILL); return the exit codes.

        The plant first, then the others together, then the recorder ``drain`` s later, so
        that it writes what is still queued.
        """
        first = [self.procs[n] for n in ('plant',) if n in self.procs]
        last = [self.procs[n] for n in ('recorder',) if n in self.procs]
        middle = [p for p in self.procs.values() if p not in first and p not in last]
        for group in (first, middle):
            stop_processes(group, grace, term_wait)
        if last:
            if first or middle:
                time.sleep(drain)  # the recorder takes what is still in its queues
            stop_processes(last, grace, term_wait)
        self.stop_monitor()
        return {name: proc.returncode for name, proc in self.procs.items()}


@dataclass
class RunOutcome:
    """What a run left: the bag, the nodes' last diagnostics, exit codes, timings, faults."""

    bag: Path
    log_dir: Path
    diagnostics: dict
    returncodes: dict
    wall_time: float
    sim_time: float
    cpu_share: dict = field(default_factory=dict)
    domain_id: int = 0
    namespace: str = '/'
    faults: list = field(default_factory=list)


def _specs(bag, mode, scenario, duration, clock, record, extra_nodes, plant_parameters,
           controller_parameters, fifo_priority):
    """Return the run's NodeSpecs: parameter overrides per node, in start order."""
    from puma_fuzzy_ctc.control.reference import scenario_names
    if scenario.name not in scenario_names():
        raise LaunchError(f'scenario {scenario.name!r} is not in config/scenarios.yaml; '
                          'the reference node loads scenarios by name from there')
    sim = clock == 'lockstep'
    # the managed nodes' realtime option: None keeps the params file's (SCHED_FIFO 50 where
    # permitted, as ros2_control_node); 0 is normal scheduling
    if fifo_priority is None and sim:
        # lockstep is paced by its round trips, not a clock: FIFO buys it nothing and
        # would put the recorder (normal scheduling) behind its ping-pong; normal unless asked
        fifo_priority = 0
    rt = {} if fifo_priority is None else {'thread_priority': int(fifo_priority)}
    params = {
        'recorder': {'output': str(Path(bag).absolute()), 'use_sim_time': sim},
        'reference': {'scenario': scenario.name, 'use_sim_time': sim},
        'controller': {'mode': mode, 'use_sim_time': sim, 'diagnostics_rate_hz': 10.0,
                       'autostart': False, **rt, **(controller_parameters or {})},
        'plant': {'clock': clock, 'initial_position': [float(x) for x in scenario.q0],
                  'duration': float(duration), 'autostart': False, **rt,
                  'start_min_subscribers': 1 + int(record) + sum(
                      1 for n in extra_nodes if n.subscribes_states),
                  **(plant_parameters or {})},
    }
    names = [n for n in NODE_ORDER if record or n != 'recorder']
    specs = [NodeSpec(n, executable_command(n), params[n]) for n in names]
    specs[-1:-1] = list(extra_nodes)  # before the plant
    return specs


def _bring_up(graph, record, extra_nodes, fifo_priority, connect_timeout, source):
    """Configure, connect and activate the run's nodes; the plant starts stepping."""
    graph.check_alone(source, connect_timeout)
    graph.watch_domain()
    # managed nodes: configured first (that creates their topics), activated last
    for name in ('controller', 'plant'):
        graph.change_state(name, 'configure', connect_timeout)
    graph.wait_connected(connect_timeout)
    # the graph shows endpoints before the writers have matched them: wait until the
    # controller's command writer has matched the plant and the recorder
    graph.wait_figure(CONTROLLER_STATUS, 'command_subscribers', 1 + int(record),
                      connect_timeout)
    if record:  # the bag gets the controller's parameters however short the run
        graph.wait_figure(RECORDER_STATUS, 'controller_parameters_ready', 1, connect_timeout)
    if fifo_priority and extra_nodes:  # plant, controller: their thread_priority
        set_fifo_priority([graph.procs[n.name] for n in extra_nodes], fifo_priority)
    graph.change_state('controller', 'activate', connect_timeout)
    graph.change_state('plant', 'activate', connect_timeout, retry=True)


def _wait_end(graph, budget, monitor, monitor_period):
    """
    Wait until the plant has finished, calling ``monitor(graph)`` every period.

    Returns the wall time it took and the processes' CPU shares over it.
    """
    t_run = time.monotonic()
    cpu0, busy0 = cpu_seconds(graph.procs), busy_seconds()
    end = t_run + budget
    while monitor is not None and time.monotonic() < end:
        # a dead process or a joining graph raises from spin; a period without the end
        # is no error here
        if wait_until(graph.finished, min(monitor_period, max(end - time.monotonic(), 0.0)),
                      0.05, graph.spin):
            break
        monitor(graph)
    graph.wait_plant_finished(max(end - time.monotonic(), 0.0), budget)
    wall = time.monotonic() - t_run
    cpu1, busy1 = cpu_seconds(graph.procs), busy_seconds()
    cpu = {n: (cpu1[n] - cpu0[n]) / wall for n in cpu1 if n in cpu0}
    if busy0 is not None and busy1 is not None:
        cpu['machine_total'] = (busy1 - busy0) / wall
    return wall, cpu


def run_graph(bag, mode, scenario, duration, clock='realtime', *, domain_id=None,
              params_file=None, log_dir=None, extra_nodes=(), plant_parameters=None,
              controller_parameters=None, connect_timeout=60.0, record=True,
              fifo_priority=None, monitor=None, monitor_period=10.0, namespace='/',
              domain_source='--domain-id', announce=None):
    """
    Run the graph on ``scenario`` for ``duration`` simulated seconds; return RunOutcome.

    Parameters
    ----------
    bag : path
        New bag directory the recorder writes (must not exist).
    mode : {'pd', 'flc', 'lyapunov'}
        The control law.
    scenario : reference.Scenario
        The reference (its name is what the reference node loads).
    duration : float
        Simulated seconds (the plant stops stepping after them).
    clock : {'realtime', 'lockstep'}
        The plant's clock.
    params_file, log_dir : path, optional
        The common params file; the logs (default: beside the bag).
    connect_timeout, monitor_period : float
        Seconds for each step of the bring-up; between two ``monitor`` calls.
    domain_id : int, optional
        The run's domain (another graph there is an error); default: a free one, probed.
    extra_nodes : sequence of NodeSpec
        More processes (e.g. the benchmark's echo node).
    plant_parameters, controller_parameters : dict, optional
        Extra parameter overrides.
    record : bool
        Start the recorder (False: no bag is written).
    fifo_priority : int, optional
        The plant's and the controller's ``thread_priority``: None (default) keeps the
        params file's (50: SCHED_FIFO where permitted, one warning and normal scheduling
        where not), 0 is normal scheduling; if > 0 the extra nodes get it too (benchmarks;
        needs CAP_SYS_NICE).
    monitor : callable, optional
        ``monitor(graph)`` is called every ``monitor_period`` wall seconds while the run
        lasts (the soak benchmark samples memory and deadline misses with it).
    namespace, domain_source : str
        Namespace of every node; where ``domain_id`` came from (for the error message).
    announce : callable, optional
        ``announce(text)`` once the domain is claimed, before any node starts.

    """
    bag = Path(bag)
    log_dir = Path(log_dir) if log_dir else bag.parent / f'{bag.name}.logs'
    # before any process starts: a params file rcl would stumble on or partly ignore, and
    # a run that cannot write its bag or logs, fail at once
    check_params_file(params_file or config_path('puma_fuzzy_ctc.yaml'))
    check_writable(bag.parent)
    check_writable(log_dir)
    specs = _specs(bag, mode, scenario, duration, clock, record, extra_nodes,
                   plant_parameters, controller_parameters, fifo_priority)
    tolerate = [s.name for s in specs if s.name not in CRITICAL]
    # the monitor claims a domain no other graph uses (graph.domain) before any node starts
    graph = claim_domain(lambda d: Graph(specs, d, log_dir, params_file, namespace,
                                         tolerate).start_monitor(), domain_id, domain_source)
    if announce is not None:
        how = domain_source if domain_id is not None else 'free, found by probing'
        announce(f'ROS domain {graph.domain_id} ({how}), namespace {graph.namespace}')
    try:
        graph.start_processes()
        _bring_up(graph, record, extra_nodes, fifo_priority, connect_timeout,
                  domain_source if domain_id is not None else 'probing')
        # realtime: duration of wall time plus slack for overruns; lockstep: generous
        budget = duration * (3.0 if clock != 'lockstep' else 60.0) + 20.0
        wall, cpu = _wait_end(graph, budget, monitor, monitor_period)
    finally:
        codes = graph.stop()
    bad = {n: c for n, c in codes.items()
           if c not in (0, -signal.SIGINT) and n not in graph._dead}
    if bad:
        raise LaunchError(f'processes did not stop cleanly: {bad}; logs in {log_dir}')
    sim_time = float(graph.plant_figures().get('sim_time_s', 'nan'))
    return RunOutcome(bag, log_dir, dict(graph.diagnostics), codes, wall, sim_time, cpu,
                      graph.domain_id, graph.namespace, list(graph.faults))
