"""
Network fault: plant and controller in two network namespaces joined by a veth pair.

The test creates two namespaces of its own and a veth pair between them (10.231.0.1/24 and
10.231.0.2/24, a private subnet that exists only inside those namespaces), runs the plant
in one and the controller and reference in the other, cuts the link mid-run
(``ip link set down``) and restores it. The plant's watchdog must hold against gravity
within ``command_timeout``, the controller's must report stale states, and the loop must
resume after the link returns. Discovery crosses the veth with
``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET`` (multicast, routed onto the veth) and Fast DDS is
limited to UDPv4 (``FASTDDS_BUILTIN_TRANSPORTS``): its default shared-memory transport
would carry the data between namespaces of one host past the cut link. Needs root and
iproute2 (skipped with the reason otherwise); the namespaces are deleted in a finally.
"""

import json
import os
import shutil
import subprocess
import sys
import threading
import time

import numpy as np
import pytest
import yaml

from puma_fuzzy_ctc.graph.launcher import executable_command, ros_environment, stop_process
from puma_fuzzy_ctc.resources import config_path

_OBSERVER = r"""
import json, sys, time
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from puma_fuzzy_ctc.nodes.qos import latest_qos
rclpy.init()
node = rclpy.create_node('netns_observer')
last = {'q': None}
def on_state(m):
    last['q'] = list(m.position)
def on_diag(m):
    for s in m.status:
        if s.name != 'plant: timing':
            continue
        out = {kv.key: kv.value for kv in s.values}
        out['t'] = time.monotonic()
        out['q'] = last['q']
        print(json.dumps(out), flush=True)
node.create_subscription(JointState, '/joint_states', on_state, latest_qos())
node.create_subscription(DiagnosticArray, '/diagnostics', on_diag, 10)
try:
    while rclpy.ok():
        rclpy.spin_once(node, timeout_sec=0.1)
except KeyboardInterrupt:
    pass
"""


def _ip(*args, check=True):
    return subprocess.run(['ip', *args], capture_output=True, text=True, timeout=10,
                          check=check)


@pytest.fixture
def namespaces():
    """Two namespaces joined by a veth pair; deleted (with the pair) at teardown."""
    if shutil.which('ip') is None:
        pytest.skip('iproute2 (ip) is not installed: apt-get install -y iproute2')
    if os.geteuid() != 0:
        pytest.skip('network namespaces need root')
    tag = os.getpid() % 100000
    a, b = f'pfc{tag}a', f'pfc{tag}b'
    va, vb = f'pfv{tag}a', f'pfv{tag}b'
    made = []
    try:
        for ns in (a, b):
            res = _ip('netns', 'add', ns, check=False)
            if res.returncode != 0:
                pytest.skip(f'cannot create a network namespace: {res.stderr.strip()}')
            made.append(ns)
        _ip('link', 'add', va, 'type', 'veth', 'peer', 'name', vb)
        _ip('link', 'set', va, 'netns', a)
        _ip('link', 'set', vb, 'netns', b)
        for ns, dev, addr in ((a, va, '10.231.0.1/24'), (b, vb, '10.231.0.2/24')):
            _ip('-n', ns, 'addr', 'add', addr, 'dev', dev)
            _ip('-n', ns, 'link', 'set', 'lo', 'up')
            _ip('-n', ns, 'link', 'set', dev, 'up')
            _ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)  # discovery multicast
        yield {'a': a, 'b': b, 'va': va, 'vb': vb}
    finally:
        for ns in made:
            _ip('netns', 'del', ns, check=False)


def _start(ns, cmd, env, log):
    with open(log, 'wb') as f:
        return subprocess.Popen(['ip', 'netns', 'exec', ns, *cmd], stdin=subprocess.DEVNULL,
                                stdout=f, stderr=subprocess.STDOUT, env=env,
                                start_new_session=True)


def _node_cmd(name, tmp_path, parameters):
    override = tmp_path / f'{name}.params.yaml'
    # JSON round trip: no shared objects, so no YAML aliases (rcl refuses them)
    plain = json.loads(json.dumps(parameters))
    override.write_text(yaml.safe_dump({name: {'ros__parameters': plain}}))
    return executable_command(name) + ['--ros-args', '--params-file',
                                       str(config_path('puma_fuzzy_ctc.yaml')),
                                       '--params-file', str(override)]


def _stop(proc):
    stop_process(proc, grace=3.0, term_wait=3.0)


class _Lines:
    """The observer's JSON lines, read by a thread (the latest is what counts)."""

    def __init__(self, proc):
        self.rows = []
        self._t = threading.Thread(target=self._read, args=(proc,), daemon=True)
        self._t.start()

    def _read(self, proc):
        for line in proc.stdout:
            try:
                self.rows.append(json.loads(line))
            except ValueError:
                pass

    def last(self, key, default=0.0):
        return float(self.rows[-1].get(key, default)) if self.rows else default

    def wait(self, what, timeout, procs, message):
        end = time.monotonic() + timeout
        while not what():
            for p in procs:
                assert p.poll() is None, f'a process exited ({p.args[3:5]}): {message}'
            assert time.monotonic() < end, f'timed out after {timeout} s: {message}'
            time.sleep(0.02)


def test_link_cut_plant_holds_and_loop_resumes(tmp_path, namespaces, domain_id):
    ns = namespaces
    env = ros_environment(domain_id)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SUBNET'
    env['FASTDDS_BUILTIN_TRANSPORTS'] = 'UDPv4'
    q0 = [0.0, 0.4, -0.3]
    plant = _start(ns['a'], _node_cmd('plant', tmp_path, {
        'initial_position': q0, 'autostart': True, 'start_min_subscribers': 2,
        'diagnostics_rate_hz': 50.0}), env, tmp_path / 'plant.log')
    procs = [plant]
    try:
        procs.append(_start(ns['b'], _node_cmd('controller', tmp_path, {
            'mode': 'pd', 'state_timeout': 0.1}), env, tmp_path / 'controller.log'))
        procs.append(_start(ns['b'], _node_cmd('reference', tmp_path, {
            'scenario': '', 'kind': 'step', 'start': q0, 'target': q0}), env,
            tmp_path / 'reference.log'))
        obs = subprocess.Popen(['ip', 'netns', 'exec', ns['a'], sys.executable, '-c',
                                _OBSERVER], stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                               stderr=subprocess.DEVNULL, text=True, env=env,
                               start_new_session=True)
        procs.append(obs)
        lines = _Lines(obs)
        t_start = time.monotonic()
        lines.wait(lambda: lines.last('fresh') > 500, 90, procs,
                   'the loop did not close across the veth')
        connected = time.monotonic() - t_start
        time.sleep(0.3)
        onsets0, fresh0 = lines.last('hold_onsets'), lines.last('fresh')
        q2_cut = lines.rows[-1]['q'][1]
        t_cut = time.monotonic()
        _ip('-n', ns['a'], 'link', 'set', ns['va'], 'down')
        lines.wait(lambda: lines.last('hold_onsets') > onsets0, 30, procs, 'no hold')
        onset_ms = lines.last('hold_onset_age_ms')
        fresh_at_hold = lines.last('fresh')
        time.sleep(1.5)
        cut = [r for r in lines.rows if r['t'] > t_cut]
        fresh_during = lines.last('fresh') - fresh0
        fresh_after_hold = lines.last('fresh') - fresh_at_hold
        band = max(abs(r['q'][1] - q2_cut) for r in cut if r['q'])
        t_up = time.monotonic()
        _ip('-n', ns['a'], 'link', 'set', ns['va'], 'up')
        _ip('-n', ns['a'], 'route', 'replace', '224.0.0.0/4', 'dev', ns['va'])
        fresh_up = lines.last('fresh')
        lines.wait(lambda: lines.last('fresh') > fresh_up + 200, 30, procs,
                   'the loop did not resume after the link came back')
        resumed = time.monotonic() - t_up
        # never before the timeout, in the plant's own clock (how much later is the host's:
        # bench safety); what was in flight, then nothing: no fresh command once it held
        assert onset_ms >= 20.0, onset_ms
        assert band < 0.005, band
        assert fresh_after_hold == 0, (fresh_during, fresh_after_hold)
        q2_all = [r['q'][1] for r in lines.rows if r['t'] > t_cut and r['q']]
        assert np.abs(np.array(q2_all) - q0[1]).max() < 0.01
        time.sleep(0.3)
    finally:
        for p in reversed(procs):
            _stop(p)
    log = (tmp_path / 'controller.log').read_text()
    assert 'no valid joint_states' in log and 'control resumes' in log, log[-2000:]
    print(f'\nnetns: loop closed {connected:.1f} s after start; link cut: hold after command '
          f'age {onset_ms:.1f} ms (timeout 20 ms), joint 2 band {band * 1e3:.3f} mrad over '
          f'1.5 s, {fresh_during:.0f} fresh cycles after the cut; loop resumed '
          f'{resumed * 1e3:.0f} ms after link up')
