"""
The one harness of the ROS tests: domain ids, node processes, the test-side probe node.

- `DOMAINS`: the one table of ROS domain ids, a range per test module, no two overlapping;
  the ``domain_id`` fixture (test/ros/conftest.py) hands out ids of its module's range.
- `start_node`: a node executable as ``ros2 run`` starts it (the package's params file,
  then the test's overrides as a params file and ``-p`` values), its output in a log file.
- `Probe`: a test-side rclpy node in the test's domain that stands in for the rest of the
  loop: publishes states, commands and trajectories, records what comes back with the
  receive time, reads ``/diagnostics``, and calls the parameter and lifecycle services
  (re-sending a request that got lost while a service's reply path was still matching).

Waits are bounded and tell what they waited for; no wait is a fixed time under 2.5 s for
discovery (a node already in a domain is found after about 2 s in a quarter of starts).
Timing figures the tests print are for the reader; the assertions are properties that hold
on a busy host too (issue 25): order of events, that a reaction happened, values, bounds.
"""

import contextlib
import json
import os
import subprocess
import time
from collections import namedtuple

import yaml

from puma_fuzzy_ctc.graph.launcher import executable_command, ros_environment
from puma_fuzzy_ctc.resources import config_path
from puma_fuzzy_ctc.wire import parse_stamp_tag

__all__ = ['DOMAINS', 'domain_range', 'next_domain', 'start_node', 'alive', 'realtime_probe',
           'lockstep_run',
           'Probe', 'State', 'Command', 'hold_trajectory', 'JOINTS', 'NS', 'Q']

NS = 1_000_000_000
JOINTS = ('joint_1', 'joint_2', 'joint_3')
#: A pose inside the joint limits (model/limits.py), the probe's default state and hold.
Q = (0.1, -0.6, 0.4)

#: ROS domain ids by test module: one table, no overlaps. `puma-fuzzy-ctc run` without a
#: domain probes 1..100 (`graph.domain.AUTO_DOMAINS`) and skips a busy one, so the tests
#: that start runs that way share that range with the explicit graph runs.
DOMAINS = {
    'test_ros_graph': range(1, 58),
    'test_recorder': range(58, 71),
    'test_replay': range(71, 84),
    'test_run_isolation': range(84, 101),
    'test_faults': range(101, 131),
    'test_hostile_input': range(131, 146),
    'test_lifecycle': range(146, 161),
    'test_qos': range(161, 171),
    'test_namespaces': range(171, 181),
    'test_safe_stop': range(181, 196),
    'test_bench_loop': range(196, 201),
    'test_netns': range(201, 211),
    'test_real_stack': range(211, 223),
    'test_mujoco_plant': range(223, 227),
    'test_live_view': range(227, 231),
    'test_off_target_start': range(231, 233),      # 232: Fast DDS's last domain id
}

_next = {}

#: SCHED_FIFO priority of the probe while it spins (and of the DDS threads it starts): it
#: stands in for nodes of the loop, which run at SCHED_FIFO 50; below them, and below the
#: burst load of `puma-fuzzy-ctc load` (90). At normal priority on a busy host the probe
#: measured the host's scheduler instead of the node under test: a parameter call to an
#: idle plant went unanswered for 30 s under 20 % burst load and a load average of 11,
#: and was answered in 0.2 s with the probe at FIFO 40 (the same load).
PROBE_PRIORITY = 20


def domain_range(module):
    """Return the domain range of test module ``module`` (its base name), or raise."""
    name = module.rsplit('.', 1)[-1]
    if name not in DOMAINS:
        raise KeyError(f'{name} has no row in test/ros/harness.py DOMAINS; add one that '
                       f'overlaps no other')
    return DOMAINS[name]


def next_domain(module):
    """Return the next domain id of ``module``'s range (starting at a point keyed by the pid)."""
    ids = domain_range(module)
    k = _next.get(module, os.getpid() % len(ids))
    _next[module] = k + 1
    return ids[k % len(ids)]


def start_node(name, domain_id, log_dir, parameters=None, *, args=(), tag='',
               namespace=None):
    """
    Start node executable ``name`` as the launcher does; return its `subprocess.Popen`.

    Parameters
    ----------
    name : str
        Executable (and node) name.
    domain_id : int
        ROS domain of the process.
    log_dir : pathlib.Path
        Where the log (``<name><tag>.log``) and the override params file go.
    parameters : dict, optional
        Overrides written as a params file after the package's (JSON round trip: no YAML
        aliases, which rcl refuses).
    args : sequence of str
        ``-p name:=value`` strings (given as ``name:=value``).
    tag : str
        Suffix of the log and params file names (a second process of the same node).
    namespace : str, optional
        ``-r __ns:=`` for the node.

    """
    cmd = executable_command(name) + ['--ros-args', '--params-file',
                                      str(config_path('puma_fuzzy_ctc.yaml'))]
    if parameters:
        override = log_dir / f'{name}{tag}.params.yaml'
        key = f'{namespace.rstrip("/")}/{name}' if namespace else name
        plain = json.loads(json.dumps(parameters))
        override.write_text(yaml.safe_dump({key: {'ros__parameters': plain}}))
        cmd += ['--params-file', str(override)]
    for p in args:
        cmd += ['-p', p]
    if namespace:
        cmd += ['-r', f'__ns:={namespace}']
    with open(log_dir / f'{name}{tag}.log', 'wb') as log:
        return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, env=ros_environment(domain_id),
                                start_new_session=True)


@contextlib.contextmanager
def realtime_probe():
    """
    Run the calling thread at SCHED_FIFO `PROBE_PRIORITY` for the block (where permitted).

    Processes started meanwhile do not inherit it (SCHED_RESET_ON_FORK); a thread that is
    already realtime is left as it is.
    """
    try:
        was = os.sched_getscheduler(0)
    except OSError:
        was = None
    if was is None or was & ~os.SCHED_RESET_ON_FORK != os.SCHED_OTHER:
        yield
        return
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK,
                              os.sched_param(PROBE_PRIORITY))
    except OSError:
        yield       # not permitted: normal scheduling, as before
        return
    try:
        yield
    finally:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def alive(*procs):
    """Return a check for `Probe.wait_for` that fails at once when a process has exited."""
    def check():
        for p in procs:
            assert p.poll() is None, f'{p.args[0]} exited with {p.returncode}'
    return check


#: A state as the probe received it: receive time (monotonic s), header stamp (ns),
#: position, velocity, effort (tuples, as in the message).
State = namedtuple('State', 't stamp q qd effort')
#: A command as the probe received it: receive time (monotonic s), data (tuple), the stamp
#: of the state it was computed from (ns; None when unlabelled).
Command = namedtuple('Command', 't data stamp')


class Probe:
    """
    The test's node: publishes what the loop's other nodes would, records what comes back.

    Parameters
    ----------
    domain_id : int
    monkeypatch : pytest.MonkeyPatch
        Used to set localhost-only discovery for this process.
    name : str
        Node name.
    command_topics : sequence of str
        Command topics recorded in `commands_on` (the first also in `commands`).
    state_reliability, command_reliability : rclpy ReliabilityPolicy, optional
        Reliability of the probe's state and command writers (default: the loop's own).
    plant_states_only : bool
        Record only states with effort (the plant's), not the probe's own.
    listen : bool
        False: no loop topics at all (no publisher or subscription that a node's start
        condition or a graph query would count), only ``/diagnostics`` and services.

    """

    def __init__(self, domain_id, monkeypatch, name='test_probe',
                 command_topics=('effort_controller/commands',), state_reliability=None,
                 command_reliability=None, plant_states_only=False, listen=True):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions

        monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
        self.ctx = rclpy.Context()
        with realtime_probe():     # the DDS threads rclpy starts inherit the priority
            rclpy.init(context=self.ctx, domain_id=domain_id,
                       signal_handler_options=SignalHandlerOptions.NO)
            self.node = rclpy.create_node(name, context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        self._plant_only = plant_states_only
        self.states = []          # State
        self.commands_on = {}     # topic -> [Command]
        self.diag = {}            # status name -> {key: value}
        self.diag_log = []        # (receive monotonic s, status name, {key: value})
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 50)
        self.commands = []
        if listen:
            self._loop_topics(command_topics, state_reliability, command_reliability)

    def _loop_topics(self, command_topics, state_reliability, command_reliability):
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        from trajectory_msgs.msg import JointTrajectory

        from puma_fuzzy_ctc.nodes.qos import trajectory_qos
        self.state_pub = self.node.create_publisher(JointState, 'joint_states',
                                                    self._writer_qos(state_reliability))
        self.cmd_pub = self.node.create_publisher(Float64MultiArray,
                                                  'effort_controller/commands',
                                                  self._writer_qos(command_reliability))
        self.traj_pub = self.node.create_publisher(JointTrajectory, 'reference/trajectory',
                                                   trajectory_qos())
        for topic in command_topics:
            self.commands_on[topic] = []
            self.node.create_subscription(Float64MultiArray, topic,
                                          self._command_callback(topic), self._reader_qos())
        if command_topics:
            self.commands = self.commands_on[command_topics[0]]
        self.node.create_subscription(JointState, 'joint_states', self._on_state,
                                      self._reader_qos())

    # -- QoS --------------------------------------------------------------------------
    @staticmethod
    def _reader_qos():
        # reliable, keep last 10: a test process that falls behind a 1 kHz topic on a
        # loaded machine keeps a short queue, so service answers are not stuck behind
        # thousands of queued samples
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        return QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST,
                          reliability=ReliabilityPolicy.RELIABLE)

    @staticmethod
    def _writer_qos(reliability):
        from rclpy.qos import HistoryPolicy, QoSProfile

        from puma_fuzzy_ctc.nodes.qos import realtime_qos
        if reliability is None:
            return realtime_qos()
        return QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=reliability)

    # -- what comes back --------------------------------------------------------------
    def _command_callback(self, topic):
        out = self.commands_on[topic]
        return lambda m: out.append(Command(time.monotonic(), tuple(m.data), parse_stamp_tag(
            m.layout.dim[0].label) if m.layout.dim else None))

    def _on_state(self, msg):
        if self._plant_only and not len(msg.effort):
            return
        self.states.append(State(time.monotonic(),
                                 msg.header.stamp.sec * NS + msg.header.stamp.nanosec,
                                 tuple(msg.position), tuple(msg.velocity), tuple(msg.effort)))

    def _on_diag(self, msg):
        now = time.monotonic()
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            self.diag[st.name] = values
            self.diag_log.append((now, st.name, values))

    def figure(self, status, key, default='nan'):
        """Return the latest value of ``key`` in diagnostic status ``status`` (a string)."""
        return self.diag.get(status, {}).get(key, default)

    def count(self, status, key):
        """Return the latest value of ``key`` in ``status`` as an int (0 before any report)."""
        return int(float(self.figure(status, key, '0')))

    # -- spinning and waiting ---------------------------------------------------------
    def spin(self, seconds):
        end = time.monotonic() + seconds
        with realtime_probe():
            while time.monotonic() < end:
                self.executor.spin_once(timeout_sec=min(0.01, max(end - time.monotonic(), 0)))

    def wait_for(self, what, timeout, check=None, message=''):
        """
        Spin until ``what()`` is true; fail after ``timeout`` s naming ``message``.

        ``check`` is a callable that raises (`alive`), or a sequence of processes that must
        keep running.
        """
        if check is not None and not callable(check):
            check = alive(*check)
        end = time.monotonic() + timeout
        with realtime_probe():
            while not what():
                if check is not None:
                    check()
                assert time.monotonic() < end, f'timed out after {timeout} s: {message}'
                self.executor.spin_once(timeout_sec=0.02)

    # -- publishing -------------------------------------------------------------------
    def now_ns(self):
        return self.node.get_clock().now().nanoseconds

    def state(self, stamp, q=(0.0, 0.0, 0.0), qd=(0.0, 0.0, 0.0), names=JOINTS):
        """Return a JointState message (not published) with header stamp ``stamp`` ns."""
        from sensor_msgs.msg import JointState
        msg = JointState(name=list(names), position=list(q), velocity=list(qd))
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp), NS)
        return msg

    def publish_state(self, q=Q, qd=(0.0, 0.0, 0.0), stamp=None):
        """Publish a state stamped now (or ``stamp``); return the stamp, ns."""
        stamp = self.now_ns() if stamp is None else int(stamp)
        self.state_pub.publish(self.state(stamp, q, qd))
        return stamp

    def command(self, data):
        from std_msgs.msg import Float64MultiArray
        return Float64MultiArray(data=[float(x) for x in data])

    def publish_command(self, tau, tag=None):
        """Publish a command, labelled with state stamp ``tag`` when given."""
        from std_msgs.msg import MultiArrayDimension

        from puma_fuzzy_ctc.wire import stamp_tag
        msg = self.command(tau)
        if tag is not None:
            msg.layout.dim = [MultiArrayDimension(label=stamp_tag(tag), size=3, stride=3)]
        self.cmd_pub.publish(msg)

    def publish_hold(self, q=Q):
        """Publish a constant reference at ``q`` (a step from q to q)."""
        self.traj_pub.publish(hold_trajectory(q))

    publish_trajectory = publish_hold

    # -- services ---------------------------------------------------------------------
    def call(self, srv_type, name, request, timeout=30.0, resend=None):
        """
        Call service ``name``; with ``resend`` (s), re-send an unanswered request.

        A request sent the moment the server shows up can be lost while the response path
        is still matching (Fast DDS); the client waits a moment after that, and idempotent
        calls (get_state, parameters) are re-sent.
        """
        client = self.node.create_client(srv_type, name)
        try:
            end = time.monotonic() + timeout
            while not client.service_is_ready():
                assert time.monotonic() < end, f'{name} not available'
                self.spin(0.05)
            self.spin(0.2)
            while True:
                future = client.call_async(request)
                sent = time.monotonic()
                while not future.done():
                    assert time.monotonic() < end, f'{name} did not answer'
                    if resend is not None and time.monotonic() - sent > resend:
                        break
                    self.spin(0.01)
                if future.done():
                    return future.result()
        finally:
            self.node.destroy_client(client)

    def state_of(self, node):
        """Return the lifecycle state label of ``node`` (get_state, re-sent when unanswered)."""
        from lifecycle_msgs.srv import GetState
        return self.call(GetState, f'/{node}/get_state', GetState.Request(),
                         resend=5.0).current_state.label

    def transition(self, node, transition_id, timeout=60.0):
        """
        Ask ``node`` for lifecycle transition ``transition_id``; True if it was made.

        A transition is not idempotent, so a request that gets no answer in 5 s is not sent
        blindly again: the node's state is read, and if the transition already happened
        (the answer was lost, not the request) that is the answer; else it is asked again.
        """
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState
        goal = {1: 'inactive', 2: 'unconfigured', 3: 'active', 4: 'inactive'}.get(
            transition_id)
        req = ChangeState.Request(transition=Transition(id=transition_id))
        end = time.monotonic() + timeout
        while True:
            try:
                return self.call(ChangeState, f'/{node}/change_state', req,
                                 timeout=min(5.0, max(end - time.monotonic(), 0.1))).success
            except AssertionError:
                if time.monotonic() >= end:
                    raise
                if goal is not None and self.state_of(node) == goal:
                    return True

    def set_parameters(self, node, **values):
        """Set parameters of ``node`` through its service; return the results."""
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter
        req = SetParameters.Request(parameters=[
            Parameter(k, value=v).to_parameter_msg() for k, v in values.items()])
        return self.call(SetParameters, f'/{node}/set_parameters', req, resend=5.0).results

    def set_parameter(self, node, name, value):
        return self.set_parameters(node, **{name: value})[0]

    def get_parameters(self, node, *names):
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python
        res = self.call(GetParameters, f'/{node}/get_parameters',
                        GetParameters.Request(names=list(names)), resend=5.0)
        return [parameter_value_to_python(v) for v in res.values]

    def others(self, seconds=1.0):
        """Return the other nodes' names seen on this domain after ``seconds`` of discovery."""
        self.spin(seconds)
        return sorted(n for n, _ in self.node.get_node_names_and_namespaces()
                      if n != self.node.get_name())

    def close(self):
        import rclpy
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.ctx)


def hold_trajectory(q, joints=JOINTS):
    """Return a JointTrajectory holding ``q`` (a step from q to q)."""
    from puma_fuzzy_ctc.control.reference import Reference
    from puma_fuzzy_ctc.nodes.convert import reference_to_trajectory
    return reference_to_trajectory(Reference([0.0], [list(q)]), tuple(joints))


def lockstep_run(tmp_path, mode, duration, domain_id, scenario='step', **options):
    """
    Run a lockstep scenario (default the step) through the graph; return (scenario, outcome, run).

    Checked here, as every lockstep test needs it: every process ended with 0, the plant
    never timed out or held, and the bag holds exactly the ``duration`` s of states.
    ``options`` go to `run_graph` (``plant_parameters``, ...).
    """
    from puma_fuzzy_ctc.bags import read_run
    from puma_fuzzy_ctc.control.reference import load_scenario
    from puma_fuzzy_ctc.graph.launcher import run_graph
    from puma_fuzzy_ctc.wire import PLANT_STATUS
    scenario = load_scenario(scenario, duration=duration)
    out = run_graph(tmp_path / 'bag', mode, scenario, duration, 'lockstep',
                    domain_id=domain_id, connect_timeout=60.0, **options)
    assert out.returncodes and all(c == 0 for c in out.returncodes.values())
    plant = out.diagnostics[PLANT_STATUS]
    assert plant['lockstep_timeouts'] == '0' and plant['holds'] == '0'
    run = read_run(out.bag, require=('joint_states', 'commands', 'reference'))
    assert run.t.size == int(round(duration / 1e-3)) + 1, run.warnings
    return scenario, out, run
