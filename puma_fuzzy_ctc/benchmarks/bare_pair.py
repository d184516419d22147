"""
The floor of rclpy at 1 kHz: a bare publisher and echo pair, run beside our own loop.

The pair is what the plant and the controller would cost if they did nothing but talk: the
publisher runs a 1 kHz steady-clock timer and publishes a 3-joint ``JointState`` stamped
with its publication time; the echo answers every state with a ``Float64MultiArray``
carrying the same stamp label as our controller's commands. The publisher times the
period of its timer and the round trip of each answer. By default the timer's callback
takes the answer from its reader, as the realtime plant's tick takes its command (no
executor callback), and the round trip ends at DDS's receipt of the answer, as the plant's
does; with ``answers='callback'`` the answers come through a subscription callback, as a
lockstep plant's commands do, and the round trip ends there. Both use the
EventsExecutor, as our nodes do by default, and report their own CPU time at the end, so
`puma-fuzzy-ctc bench loop` can give the plant's and the controller's cost as ratios to the
pair measured in the same benchmark run, on the same machine, under the same load.

``python -m puma_fuzzy_ctc.benchmarks.bare_pair ROLE --duration S --out FILE`` runs one
side (ROLE ``publisher`` or ``echo``); `run_pair` starts both in their own ROS domain and
returns the figures.
"""

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

__all__ = ['run_pair', 'main', 'PAIR_STATE_TOPIC', 'PAIR_ECHO_TOPIC']

PAIR_STATE_TOPIC = 'bare_pair/joint_states'
PAIR_ECHO_TOPIC = 'bare_pair/commands'
_NS = 1_000_000_000


def _percentile(values, q):
    if not values:
        return float('nan')
    ordered = sorted(values)
    k = min(len(ordered) - 1, max(0, int(round(q / 100.0 * (len(ordered) - 1)))))
    return ordered[k]


def _cpu_seconds():
    use = resource.getrusage(resource.RUSAGE_SELF)
    return use.ru_utime + use.ru_stime


def _qos():
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                      reliability=ReliabilityPolicy.RELIABLE)


def _spin_until(node, seconds):
    from rclpy.experimental import EventsExecutor
    executor = EventsExecutor()
    executor.add_node(node)
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)
    executor.remove_node(node)


class _Ticks:
    """
    The publisher's 1 kHz tick and its figures: round trips, periods, fresh steps.

    A fresh step, as the plant counts them: the tick is on time (at most half a period
    after its deadline) and the answer to the last state came before it. The share is
    of the 1 ms deadlines, not of the ticks: rcl's timer skips the deadlines a late tick
    has passed, while the plant steps every simulated millisecond (a late one catches up
    and is not fresh), so a deadline without a tick is a missed step here too.
    """

    def __init__(self, msg, pub, replies):
        self.msg, self.pub, self.replies = msg, pub, replies
        self.sent, self.rtt, self.period = {}, [], []
        self.last, self.recording, self.grid = 0, False, 0   # grid: the timer's deadlines
        self.last_label, self.answered, self.fresh, self.steps = None, False, 0, 0
        self.first = None       # the tick before the first recorded one, perf ns

    def deadlines(self):
        """Return the 1 ms deadlines from the tick before the first recorded one to the last."""
        if self.first is None:
            return 0
        return max(self.steps, round((self.last - self.first) / 1_000_000))

    def fresh_share(self):
        """Return the share of deadlines with a fresh step, %."""
        return 100.0 * self.fresh / max(self.deadlines(), 1)

    def on_answer(self, reply, received=None):
        label = reply.layout.dim[0].label if reply.layout.dim else ''
        sent_at = self.sent.pop(label, None)
        if sent_at is not None and self.recording:
            # taken: publication to DDS's receipt of the answer, as the realtime plant
            # measures its own; callback: to the callback, as a lockstep step is timed
            self.rtt.append((received or time.time_ns()) - sent_at)
        return label == self.last_label

    def on_callback(self, reply):
        self.answered = self.on_answer(reply) or self.answered

    def on_timer(self):
        now = time.perf_counter_ns()
        if self.replies is not None:
            taken = self.replies.take()
            answered = taken is not None and self.on_answer(taken[0],
                                                            taken[1]['received_timestamp'])
        else:
            answered = self.answered
        self.answered = False
        if self.last and self.recording:
            if self.first is None:
                self.first = self.last
            self.period.append(now - self.last)
            self.steps += 1
            on_time = (time.monotonic_ns() - self.grid) % 1_000_000 <= 500_000
            if answered and on_time and now - self.last <= 1_500_000:
                self.fresh += 1
        self.last = now
        stamp = time.time_ns()
        self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(stamp, _NS)
        label = 'state_stamp_ns=' + str(stamp)
        if len(self.sent) > 1000:
            self.sent.clear()
        self.sent[label] = stamp
        self.last_label = label
        self.pub.publish(self.msg)


def _publisher(duration, warmup, priority=0, answers='taken'):
    from rclpy.clock import Clock, ClockType
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray
    from puma_fuzzy_ctc.nodes.qos import PolledSubscription

    node = Node('bare_publisher')
    msg = JointState(name=['joint_1', 'joint_2', 'joint_3'], position=[0.0] * 3,
                     velocity=[0.0] * 3, effort=[0.0] * 3)
    pub = node.create_publisher(JointState, PAIR_STATE_TOPIC, _qos())
    # 'taken': the answers are taken in the tick, as the plant's realtime tick takes its
    # commands; 'callback': they come through the executor, as the lockstep plant's do
    replies = (PolledSubscription(node, Float64MultiArray, PAIR_ECHO_TOPIC, _qos())
               if answers == 'taken' else None)
    ticks = _Ticks(msg, pub, replies)
    if replies is None:
        node.create_subscription(Float64MultiArray, PAIR_ECHO_TOPIC, ticks.on_callback, _qos())
    ticks.grid = time.monotonic_ns()
    node.create_timer(1e-3, ticks.on_timer, clock=Clock(clock_type=ClockType.STEADY_TIME))
    scheduling = _set_priority(priority)
    _spin_until(node, warmup)
    ticks.recording = True
    cpu0, wall0 = _cpu_seconds(), time.monotonic()
    _spin_until(node, duration)
    cpu, wall = _cpu_seconds() - cpu0, time.monotonic() - wall0
    if replies is not None:
        replies.destroy()
    node.destroy_node()
    rtt, period = ticks.rtt, ticks.period
    return {'role': 'publisher', 'cpu_s': cpu, 'wall_s': wall, 'states': len(period) + 1,
            'answers': len(rtt), 'cpu_share': cpu / wall, 'scheduling': scheduling,
            'answers_by': answers,
            'rtt_p50_ms': _percentile(rtt, 50) / 1e6, 'rtt_p99_ms': _percentile(rtt, 99) / 1e6,
            'period_p50_ms': _percentile(period, 50) / 1e6,
            'period_p99_ms': _percentile(period, 99) / 1e6,
            'fresh_share': ticks.fresh_share(), 'deadlines': ticks.deadlines(),
            'ticks': ticks.steps}


def _echo(duration, warmup, priority=0):
    from rclpy.node import Node
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    node = Node('bare_echo')
    reply = Float64MultiArray()
    reply.layout.dim = [MultiArrayDimension(label='', size=3, stride=3)]
    dim = reply.layout.dim[0]
    pub = node.create_publisher(Float64MultiArray, PAIR_ECHO_TOPIC, _qos())
    count = [0]

    def on_state(state):
        stamp = state.header.stamp.sec * _NS + state.header.stamp.nanosec
        p = state.position
        reply.data = (p[0], p[1], p[2])
        dim.label = 'state_stamp_ns=' + str(stamp)
        pub.publish(reply)
        count[0] += 1

    node.create_subscription(JointState, PAIR_STATE_TOPIC, on_state, _qos())
    _set_priority(priority)
    _spin_until(node, warmup)
    cpu0, wall0, n0 = _cpu_seconds(), time.monotonic(), count[0]
    _spin_until(node, duration)
    cpu, wall = _cpu_seconds() - cpu0, time.monotonic() - wall0
    node.destroy_node()
    return {'role': 'echo', 'cpu_s': cpu, 'wall_s': wall, 'answered': count[0] - n0,
            'cpu_share': cpu / wall}


def _set_priority(priority):
    """
    Put every thread of this process under SCHED_FIFO ``priority``; say what holds.

    A refusal (no permission, a priority outside the kernel's range) leaves normal
    scheduling and is said in the returned string; it never raises.
    """
    if priority <= 0:
        return 'SCHED_OTHER'
    try:
        for tid in os.listdir('/proc/self/task'):
            try:
                os.sched_setscheduler(int(tid), os.SCHED_FIFO, os.sched_param(priority))
            except (FileNotFoundError, ProcessLookupError):
                pass  # the thread ended meanwhile
    except OSError as exc:
        return f'SCHED_OTHER (SCHED_FIFO {priority} refused: {exc.strerror or exc})'
    return f'SCHED_FIFO {priority}'


def run_pair(duration=10.0, warmup=2.0, domain_id=None, priority=0, answers='taken'):
    """
    Run the bare pair for ``duration`` s and return its figures.

    Parameters
    ----------
    duration : float
        Measured seconds (after ``warmup`` s of discovery and warm-up, in both processes).
    warmup : float
        Seconds before measuring; the echo starts first and warms up a little longer.
    domain_id : int, optional
        ROS domain of the pair (default: one derived from the process id, away from the
        graph's).
    priority : int
        If > 0, every thread of both sides under SCHED_FIFO at this priority (set once
        rclpy and the node are up, so the DDS threads are included), like our nodes'
        ``thread_priority`` with ``realtime_scope`` process.
    answers : {'taken', 'callback'}
        How the publisher gets the echo's answers: taken from its reader in the timer's
        callback (as the realtime plant's tick takes its commands; the round trip ends at
        DDS's receipt) or through the executor in a subscription callback (as the lockstep
        plant gets them, and as the issue's pair did; the round trip ends at the callback).

    Returns
    -------
    dict
        ``publisher_cpu_per_sim_s`` and ``echo_cpu_per_sim_s`` (CPU seconds per second of
        1 kHz states), ``rtt_p50_ms``, ``rtt_p99_ms`` (a state's publication to DDS's
        receipt of its answer, as the plant measures its own), ``period_p99_ms``,
        ``fresh_share`` (% of ticks on time that took the answer to the state before them:
        the plant's count for the pair), ``scheduling``, counts.

    Raises
    ------
    LaunchError
        A side exited with a non-zero code (or without writing its figures): names the
        side and the code.

    """
    import subprocess
    from puma_fuzzy_ctc.errors import LaunchError
    from puma_fuzzy_ctc.graph.launcher import ros_environment
    domain = domain_id if domain_id is not None else 150 + os.getpid() % 80
    env = ros_environment(domain)
    with tempfile.TemporaryDirectory() as tmp:
        outs = {role: Path(tmp) / f'{role}.json' for role in ('echo', 'publisher')}
        procs = {}
        for role, extra in (('echo', 1.0), ('publisher', 0.0)):
            procs[role] = subprocess.Popen(
                [sys.executable, '-m', 'puma_fuzzy_ctc.benchmarks.bare_pair', role,
                 '--duration', str(duration + extra), '--warmup', str(warmup),
                 '--priority', str(int(priority)), '--answers', answers,
                 '--out', str(outs[role])], env=env)
        try:
            for proc in procs.values():
                proc.wait(timeout=duration + warmup + 60)
        finally:
            for proc in procs.values():
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
        for role, proc in procs.items():
            if proc.returncode != 0 or not outs[role].is_file():
                raise LaunchError(f'bare pair: the {role} side exited with code '
                                  f'{proc.returncode} without writing its figures (its '
                                  f'stderr is above)')
        res = {role: json.loads(path.read_text()) for role, path in outs.items()}
    pub, echo = res['publisher'], res['echo']
    # one state a millisecond: the states sent (answered) are the simulated milliseconds
    return {'publisher_cpu_per_sim_s': pub['cpu_s'] / max(pub['states'], 1) * 1000.0,
            'echo_cpu_per_sim_s': echo['cpu_s'] / max(echo['answered'], 1) * 1000.0,
            'rtt_p50_ms': pub['rtt_p50_ms'], 'rtt_p99_ms': pub['rtt_p99_ms'],
            'period_p99_ms': pub['period_p99_ms'], 'fresh_share': pub['fresh_share'],
            'scheduling': pub['scheduling'], 'answers_by': pub['answers_by'],
            'states': pub['states'], 'deadlines': pub['deadlines'],
            'answers': pub['answers'], 'domain_id': domain, 'duration_s': duration}


def main(argv=None):
    """Run one side of the pair and write its figures as JSON."""
    parser = argparse.ArgumentParser(prog='python -m puma_fuzzy_ctc.benchmarks.bare_pair')
    parser.add_argument('role', choices=('publisher', 'echo', 'pair'))
    parser.add_argument('--duration', type=float, default=10.0)
    parser.add_argument('--warmup', type=float, default=2.0)
    parser.add_argument('--priority', type=int, default=0,
                        help='SCHED_FIFO priority of every thread (default 0: normal)')
    parser.add_argument('--answers', choices=('taken', 'callback'), default='taken',
                        help="the publisher takes the answers in its timer (default) or "
                             "gets them in a subscription callback")
    parser.add_argument('--out', default='-')
    args = parser.parse_args(argv)
    if args.role == 'pair':
        res = run_pair(args.duration, args.warmup, priority=args.priority,
                       answers=args.answers)
    else:
        import rclpy
        rclpy.init()
        try:
            if args.role == 'publisher':
                res = _publisher(args.duration, args.warmup, args.priority, args.answers)
            else:
                res = _echo(args.duration, args.warmup, args.priority)
        finally:
            rclpy.try_shutdown()
    text = json.dumps(res, indent=1)
    if args.out == '-':
        print(text)
    else:
        Path(args.out).write_text(text)
    return 0


if __name__ == '__main__':
    sys.exit(main())
