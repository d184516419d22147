"""
The launcher's view of the ROS graph: its own node in the run's domain.

`GraphMonitor` is the half of `puma_fuzzy_ctc.graph.launcher.Graph` that talks ROS: it
starts the launcher's node (``puma_launcher_<start us>_<pid>``, localhost discovery),
keeps the latest ``/diagnostics`` status of every node, watches the domain for another
graph (`puma_fuzzy_ctc.graph.domain`), waits until the run's endpoints match, calls the
managed nodes' lifecycle services and waits for figures and the plant's end. `Graph` adds
the processes; `spin` calls its ``_check_processes`` so that every wait notices a death.

This is the one module outside ``nodes/`` and ``benchmarks/`` that uses rclpy: the launcher
sits below the command line, which may not import ``nodes/``. rclpy and the message types
are imported inside the methods that start and use the node, so importing the module (and
``graph/``) needs no ROS; test/packaging/test_layers.py keeps it the only one.
"""

import os
import time

from puma_fuzzy_ctc.errors import LaunchError
from puma_fuzzy_ctc.graph.domain import (PROBE_WINDOW, describe_nodes, domain_in_use,
                                         foreign_nodes, launcher_node_name)
from puma_fuzzy_ctc.graph.processes import wait_until
from puma_fuzzy_ctc.wire import (COMMAND_TOPIC, DIAGNOSTICS_TOPIC, PLANT_STATUS, STATE_TOPIC,
                                 TRAJECTORY_TOPIC, resolve)

__all__ = ['GraphMonitor', 'GRAPH']

_WATCH_PERIOD = 1.0  #: s between two looks for another graph in the domain during a run

#: Who must be connected before the run starts: topic -> (publishers, subscribers).
GRAPH = {
    STATE_TOPIC: (('plant',), ('controller', 'recorder')),
    COMMAND_TOPIC: (('controller',), ('plant', 'recorder')),
    TRAJECTORY_TOPIC: (('reference',), ('controller', 'recorder')),
    DIAGNOSTICS_TOPIC: (('plant', 'controller'), ('recorder',)),
}


class GraphMonitor:
    """
    The launcher's node in domain ``domain_id`` for the run's ``nodes`` in ``namespace``.

    ``nodes`` are objects with a ``name`` (`puma_fuzzy_ctc.graph.launcher.NodeSpec`).
    Subclasses may override ``_check_processes`` (raise for a dead process) and
    ``log_tail`` (a node's last log lines, for the messages).
    """

    def __init__(self, nodes, domain_id, namespace):
        self.nodes = list(nodes)
        self.domain_id = int(domain_id)
        self.namespace = namespace
        self.own_nodes = {resolve(spec.name, namespace) for spec in self.nodes}
        self.diagnostics = {}
        self.monitor_name = None
        self._watching = False   # once the processes start: another graph is an error
        self._t_monitor = 0.0    # when the monitor node was created (monotonic s)
        self._next_watch = 0.0
        self._ctx = self._node = self._exec = None

    def _check_processes(self):
        """Raise LaunchError for a process that died (here: none to check)."""

    def log_tail(self, name, lines=5):
        """Return the last lines of node ``name``'s log (here: none)."""
        return ''

    def start_monitor(self):
        """Start the launcher's own node in the run's domain (localhost discovery)."""
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        saved = {k: os.environ.get(k) for k in ('ROS_AUTOMATIC_DISCOVERY_RANGE',
                                                'ROS_LOCALHOST_ONLY')}
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        os.environ.pop('ROS_LOCALHOST_ONLY', None)
        try:
            self._ctx = rclpy.Context()
            rclpy.init(context=self._ctx, domain_id=self.domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
        self.monitor_name = launcher_node_name()
        self._node = rclpy.create_node(self.monitor_name, context=self._ctx,
                                       start_parameter_services=False)
        self._t_monitor = time.monotonic()
        self._exec = SingleThreadedExecutor(context=self._ctx)
        self._exec.add_node(self._node)
        self._node.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC,
                                       self._on_diagnostics, 10)
        return self

    def stop_monitor(self):
        """Stop the launcher's own node (idempotent)."""
        import rclpy
        if self._node is not None:
            self._exec.remove_node(self._node)
            self._node.destroy_node()
            self._exec.shutdown()
            rclpy.try_shutdown(context=self._ctx)
            self._node = None

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = {kv.key: kv.value for kv in status.values}

    def _foreign(self, own=None):
        own = self.own_nodes if own is None else own
        return foreign_nodes(self._node.get_node_names_and_namespaces(), self.monitor_name,
                             own)

    def other_graph(self, window=PROBE_WINDOW):
        """Return the nodes of another graph seen in the domain within ``window`` s."""
        found = []

        def seen():  # before our nodes start, a node of any name is another graph's
            found[:] = self._foreign(own=())
            return bool(found)
        wait_until(seen, window, 0.05, self._spin_once)
        return found

    def watch_domain(self):
        """From now on, a node that is not one of ours, or a second of ours, stops the run."""
        self._watching = True
        self._next_watch = time.monotonic() + _WATCH_PERIOD

    def _check_domain(self):
        if not self._watching or time.monotonic() < self._next_watch:
            return
        self._next_watch = time.monotonic() + _WATCH_PERIOD
        others = self._foreign()
        if others:
            raise LaunchError(f'another graph joined ROS domain {self.domain_id} during the '
                              f'run (nodes {describe_nodes(others)}); the run was stopped, '
                              'its messages may be in the bag')

    def check_alone(self, source, timeout):
        """
        Once our nodes are listed, raise if another graph is in the domain (before any call).

        A graph the probe missed, or one named like ours, is caught here: the
        check waits until our nodes are listed and the monitor has watched the domain for
        `PROBE_WINDOW` s in all. A graph seen now has not been driven by this run: no
        service of a node has been called yet. ``source`` is where the domain came from.
        """
        watched = self._t_monitor + PROBE_WINDOW

        def ready():
            names = {resolve(n, ns) for n, ns in self._node.get_node_names_and_namespaces()}
            return self.own_nodes <= names and time.monotonic() >= watched
        # spin checks the processes: a node that died at start-up is named at once
        wait_until(ready, max(timeout, PROBE_WINDOW), 0.05, self.spin)
        others = self._foreign()
        if others:
            raise domain_in_use(self.domain_id, source, others)

    def _spin_once(self, seconds):
        self._exec.spin_once(timeout_sec=seconds)

    def spin(self, seconds):
        """Serve the monitor for ``seconds`` (wall), checking processes and the domain."""
        def check():
            self._check_processes()
            self._check_domain()
            return False
        wait_until(check, seconds, 0.05, self._spin_once)

    def _wait(self, condition, timeout, step, message):
        """Spin until ``condition()``; raise LaunchError(``message()``) after ``timeout``."""
        if not wait_until(condition, timeout, step, self.spin):
            raise LaunchError(message())

    def missing_connections(self):
        """Return what is not connected yet, as short phrases (empty: all connected)."""
        ns = self.namespace
        wanted = {spec.name for spec in self.nodes}
        names = {n for n, space in self._node.get_node_names_and_namespaces() if space == ns}
        missing = [f'node {n}' for n in sorted(wanted - names)]
        for topic, (pubs, subs) in GRAPH.items():
            full = resolve(topic, ns)
            have_p = {i.node_name for i in self._node.get_publishers_info_by_topic(full)}
            have_s = {i.node_name for i in self._node.get_subscriptions_info_by_topic(full)}
            missing += [f'{n} publishing {full}' for n in pubs if n in wanted
                        and n not in have_p]
            missing += [f'{n} subscribed to {full}' for n in subs if n in wanted
                        and n not in have_s]
        return missing

    def wait_connected(self, timeout=60.0):
        """Wait until every node is up and every topic of the run is matched."""
        self._wait(lambda: not self.missing_connections(), timeout, 0.1,
                   lambda: f'graph not connected after {timeout:g} s; missing: '
                           f'{", ".join(self.missing_connections())}')
        self.spin(0.3)  # let latched messages (the trajectory) arrive

    def change_state(self, node, transition, timeout=10.0, retry=False):
        """
        Ask managed node ``node`` for lifecycle ``transition`` ('configure', 'activate', ...).

        With ``retry`` a refusal is retried every 0.1 s until ``timeout`` (the plant refuses
        activate until its start condition holds).
        """
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        service = resolve(f'{node}/change_state', self.namespace)
        client = self._node.create_client(ChangeState, service)
        end = time.monotonic() + timeout
        try:
            self._wait(client.service_is_ready, timeout, 0.05,
                       lambda: f'service {service} not available after {timeout:g} s')
            while True:
                future = client.call_async(ChangeState.Request(
                    transition=Transition(label=transition)))
                self._wait(future.done, max(end - time.monotonic(), 0.0), 0.02,
                           lambda: f'service {service} did not answer in {timeout:g} s')
                if future.result().success:
                    return
                if not retry or time.monotonic() > end:
                    raise LaunchError(f'{node} refused {transition}: {self.log_tail(node, 2)}')
                self.spin(0.1)
        finally:
            self._node.destroy_client(client)

    def wait_figure(self, status, key, minimum, timeout):
        """Wait until diagnostics ``status`` report ``key`` >= ``minimum``."""
        def reached():
            try:
                return float(self.diagnostics.get(status, {}).get(key, '-inf')) >= minimum
            except ValueError:
                return False
        self._wait(reached, timeout, 0.05,
                   lambda: f'{status!r} did not report {key} >= {minimum} within '
                           f'{timeout:g} s (last: {self.diagnostics.get(status)})')

    def plant_figures(self):
        """Return the plant's latest diagnostics values (strings), or {}."""
        return self.diagnostics.get(PLANT_STATUS, {})

    def finished(self):
        """Return whether the plant reports that its duration has elapsed (or it diverged)."""
        return self.plant_figures().get('finished') == 'True'

    def wait_plant_finished(self, timeout, budget=None):
        """Wait until the plant reports that its duration has elapsed (or it diverged)."""
        self._wait(self.finished, timeout, 0.05,
                   lambda: f'the run did not finish within {budget or timeout:g} s of wall time '
                           f'(simulated time reached '
                           f'{self.plant_figures().get("sim_time_s", "?")} s)')
        self.spin(0.3)  # last commands and diagnostics reach the recorder
