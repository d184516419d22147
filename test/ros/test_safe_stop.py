"""
The safe reaction against real processes: a moving arm whose controller dies.

Issue 13 item 1: plant, controller and reference started standalone with the params file
(the step, mode lyapunov), the controller SIGKILLed 0.12 s into the step with the joints
at about 1.9 rad/s (with today's gains: 1.6 rad/s at 0.12 s, 1.87 rad/s at 0.18 s). The
plant's drive must brake and hold (docs/drive.md): every joint within 0.3 rad of where it
was at the kill, |q'| < 0.01 rad/s once settled, no stop touched. Before the
brake-and-hold law the gravity hold let the joints drift 2.65 / 3.78 / 2.21 rad into two
hard stops. ROS domains 161..180, discovery on this host, bounded waits,
every process stopped at teardown; ``pytest -s`` prints the figures (docs/reliability.md).
"""

import itertools
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
import yaml

from puma_fuzzy_ctc.graph.launcher import executable_command, ros_environment
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS
from puma_fuzzy_ctc.resources import config_path
from puma_fuzzy_ctc.wire import COMMAND_TOPIC, STATE_TOPIC, parse_stamp_tag

_IDS = itertools.count()
_NS = 1_000_000_000
#: Kill times into the step (from the first state that moves): the issue's 0.12 s, and
#: 0.18 s, where the default lyapunov gains bring the joints to the issue's 1.87 rad/s (at
#: 0.12 s they are at about 1.6 rad/s since the fuzzy modes' Ku is derived).
KILL_S = (0.12, 0.18)
OBSERVE_S = 2.5         # of hold observed after the kill, as in the issue
SETTLED_S = 0.5         # |q'| bar checked over the last this many seconds
DRIFT_BAR = 0.3         # rad, issue 13
SPEED_BAR = 0.01        # rad/s, issue 13


def _node(name, domain_id, log_dir, parameters=None):
    """Start node ``name`` with the params file (and overrides) in its own session."""
    cmd = executable_command(name) + ['--ros-args', '--params-file',
                                      str(config_path('puma_fuzzy_ctc.yaml'))]
    if parameters:
        override = log_dir / f'{name}.params.yaml'
        plain = json.loads(json.dumps(parameters))
        override.write_text(yaml.safe_dump({name: {'ros__parameters': plain}}))
        cmd += ['--params-file', str(override)]
    with open(log_dir / f'{name}.log', 'wb') as log:
        return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, env=ros_environment(domain_id),
                                start_new_session=True)


class _StateProbe:
    """A test-side node recording /joint_states (stamped by the plant's system clock)."""

    def __init__(self, domain_id, monkeypatch):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.signals import SignalHandlerOptions
        from sensor_msgs.msg import JointState

        from puma_fuzzy_ctc.nodes.qos import realtime_qos

        monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        monkeypatch.delenv('ROS_LOCALHOST_ONLY', raising=False)
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node('safe_stop_probe', context=self.ctx)
        self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        from std_msgs.msg import Float64MultiArray
        self.domain_id = domain_id
        self.states = []          # (stamp s, q, qd)
        self.commands = []        # stamp (s) of the state each command was computed from
        self.onset = None         # stamp (s) of the first state that moves
        self.node.create_subscription(JointState, STATE_TOPIC, self._on_state,
                                      realtime_qos())
        self.node.create_subscription(Float64MultiArray, COMMAND_TOPIC, self._on_command,
                                      realtime_qos())

    def _on_command(self, msg):
        tag = parse_stamp_tag(msg.layout.dim[0].label) if msg.layout.dim else None
        if tag is not None:
            self.commands.append(tag / _NS)

    def _on_state(self, msg):
        stamp = (msg.header.stamp.sec * _NS + msg.header.stamp.nanosec) / _NS
        self.states.append((stamp, tuple(msg.position), tuple(msg.velocity)))
        if self.onset is None and max(abs(v) for v in msg.velocity) > 1e-3:
            self.onset = stamp

    def spin_until(self, what, timeout, alive=(), message=''):
        end = time.monotonic() + timeout
        while not what():
            for p in alive:
                assert p.poll() is None, f'{message}: a process exited ({p.returncode})'
            assert time.monotonic() < end, f'timed out after {timeout} s: {message}'
            self.executor.spin_once(timeout_sec=0.005)

    def others(self, seconds=1.0):
        """Names of the other nodes seen on this domain after ``seconds`` of discovery."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.05)
        return sorted(n for n, _ in self.node.get_node_names_and_namespaces()
                      if n != self.node.get_name())

    def close(self):
        import rclpy
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.ctx)


@pytest.fixture
def probe(monkeypatch):
    """Return the test's probe on a domain of 161..180 where no other node is seen."""
    start = os.getpid() * 3 + next(_IDS)
    for k in range(20):
        p = _StateProbe(161 + (start + k) % 20, monkeypatch)
        if not p.others():
            break
        p.close()
    else:
        pytest.fail('every domain of 161..180 has other nodes on it')
    yield p
    p.close()


def _kill_mid_step(tmp_path, procs, probe, kill_s, plant_parameters=None):
    """
    Run the issue's case; return (speed at the kill, drift, residual speed, margin).

    Reference first (latched), then the controller; the plant starts once the controller
    and the probe subscribe to its states. Skips when the kill could not be placed.
    """
    domain_id = probe.domain_id
    ref = _node('reference', domain_id, tmp_path)
    ctrl = _node('controller', domain_id, tmp_path)
    plant = _node('plant', domain_id, tmp_path,
                  {'start_min_subscribers': 2, **(plant_parameters or {})})
    procs += [ref, ctrl, plant]
    probe.spin_until(lambda: probe.onset is not None, 90, (ref, ctrl, plant), 'step started')
    # The kill goes by the clock the plant stamps its states with (system time, realtime
    # plant), not by the states this probe has seen: on a loaded machine the probe lags.
    probe.spin_until(lambda: time.time() >= probe.onset + kill_s, 10, (ref, ctrl, plant),
                     'kill time')
    os.killpg(ctrl.pid, signal.SIGKILL)
    t_kill = time.time()
    ctrl.wait(timeout=5)
    probe.spin_until(lambda: probe.states[-1][0] >= t_kill + OBSERVE_S, 30, (plant,),
                     'states of the hold')
    stamps = np.array([s[0] for s in probe.states])
    q = np.array([s[1] for s in probe.states])
    qd = np.array([s[2] for s in probe.states])
    k = int(np.searchsorted(stamps, t_kill, side='right')) - 1   # the state at the kill
    after = stamps > t_kill
    window = stamps <= t_kill + OBSERVE_S
    hold_q, hold_qd = q[after & window], qd[after & window]
    drift = np.abs(hold_q - q[k]).max(axis=0)
    settled = stamps[after & window] >= t_kill + OBSERVE_S - SETTLED_S
    residual = np.abs(hold_qd[settled]).max(axis=0)
    lo, hi = np.array(POSITION_LIMITS).T
    margin = np.minimum(q[after] - lo, hi - q[after]).min(axis=0)
    print(f'\nsafe stop{" " + str(plant_parameters) if plant_parameters else ""}: killed '
          f'{t_kill - probe.onset:.3f} s into the step at |q\'| '
          f'{np.abs(qd[k]).round(3).tolist()} rad/s; drift {drift.round(4).tolist()} rad; '
          f'|q\'| max over the last {SETTLED_S} s of {OBSERVE_S} s '
          f'{residual.tolist()} rad/s; closest approach to a stop {margin.round(3).tolist()} '
          f'rad; {int(after.sum())} states after the kill')
    # a command computed from a state after the kill: a controller is still alive
    late = [t for t in probe.commands if t > t_kill + 0.005]
    assert not late, (f'{len(late)} commands answer states after the kill: another graph '
                      f'on domain {domain_id}? nodes {probe.others(0.1)}')
    if t_kill - probe.onset > kill_s + 0.05 or np.abs(qd[k]).min() < 1.0:
        # this process was starved (load) between the step's start and the kill: the fault
        # did not happen where the test puts it, so nothing is measured
        pytest.skip(f'the kill came {t_kill - probe.onset:.3f} s into the step (machine '
                    'too loaded for this test)')
    return np.abs(qd[k]), drift, residual, margin


@pytest.mark.parametrize('kill_s', KILL_S)
def test_controller_sigkill_mid_step_the_drive_brakes_and_holds(tmp_path, procs, probe,
                                                                kill_s):
    """Kill the controller mid-step: every joint stops within 0.3 rad and holds."""
    _, drift, residual, margin = _kill_mid_step(tmp_path, procs, probe, kill_s)
    assert np.all(drift <= DRIFT_BAR), drift
    assert np.all(residual < SPEED_BAR), residual
    assert np.all(margin > 1e-3), margin


def test_gravity_hold_alone_fails_the_bars(tmp_path, procs, probe):
    """
    Positive control: hold gains 0 (the earlier reaction, G(q) only) drifts into stops.

    The same run with the plant's ``hold_kp``/``hold_kd`` set to 0 reproduces the issue's
    failure, so the test above measures the hold law and the parameters reach the drive.
    """
    zero = [0.0, 0.0, 0.0]
    _, drift, _, margin = _kill_mid_step(tmp_path, procs, probe, KILL_S[0],
                                         {'hold_kp': zero, 'hold_kd': zero})
    assert drift.max() > 1.0 and margin.min() < 1e-3, (drift, margin)
