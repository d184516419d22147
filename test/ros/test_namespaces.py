"""
Two arms side by side in one ROS domain, each in its own namespace, without cross-talk.

Each arm is a plant, a controller and a reference started with ``-r __ns:=/armN`` and the
package's params file (keyed ``/**/<node>``, so it applies in a namespace). The loop's
topic names are relative, so ``/arm1`` and ``/arm2`` have their own ``joint_states``,
``effort_controller/commands`` and ``reference/trajectory``; only ``/diagnostics`` is
shared, with statuses told apart by ``hardware_id`` and the ``node`` value. Domain ids of
test/ros/harness.py's table; every wait is bounded and every process is stopped at the end.
"""

import time

from puma_fuzzy_ctc.graph.launcher import stop_process
from puma_fuzzy_ctc.wire import CONTROLLER_STATUS, PLANT_STATUS

from harness import Probe, start_node

ARMS = ('/arm1', '/arm2')
_NS = 1_000_000_000


#: The name the graph gives an endpoint whose node it has not learnt yet (discovery sees
#: the endpoint first; on a busy host the node's name can follow it by seconds).
_UNKNOWN = '_NODE_NAME_UNKNOWN_'


def _named_endpoints(watcher, topic, procs):
    """Return ``topic``'s (publishers, subscribers) as {(namespace, node)}, every node named."""
    found = {}

    def named():
        node = watcher.node
        found['pubs'] = {(i.node_namespace, i.node_name)
                         for i in node.get_publishers_info_by_topic(topic)}
        found['subs'] = {(i.node_namespace, i.node_name)
                         for i in node.get_subscriptions_info_by_topic(topic)}
        return not any(n == _UNKNOWN for _, n in found['pubs'] | found['subs'])

    watcher.wait_for(named, 30, procs, f'the graph to name the nodes of {topic}')
    return found['pubs'], found['subs']


class _Watcher(Probe):
    """The probe, recording both arms' loop topics and the root ones (none of its own)."""

    def __init__(self, domain_id, monkeypatch):
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        from puma_fuzzy_ctc.nodes.qos import realtime_qos

        super().__init__(domain_id, monkeypatch, name='namespace_watcher', listen=False)
        self.stamps = {ns: set() for ns in ('',) + ARMS}     # state stamps per namespace
        self.tags = {ns: [] for ns in ('',) + ARMS}          # command stamp labels
        self.by_node = {}                                     # (name, node) -> status
        for ns in ('',) + ARMS:
            # one-argument callbacks: rclpy passes message info to two-argument ones
            self.node.create_subscription(JointState, f'{ns}/joint_states',
                                          self._state_callback(ns), realtime_qos())
            self.node.create_subscription(Float64MultiArray, f'{ns}/effort_controller/commands',
                                          self._command_callback(ns), realtime_qos())

    def _state_callback(self, ns):
        stamps = self.stamps[ns]
        return lambda m: stamps.add(m.header.stamp.sec * _NS + m.header.stamp.nanosec)

    def _command_callback(self, ns):
        tags = self.tags[ns]
        return lambda m: tags.append(m.layout.dim[0].label if m.layout.dim else '')

    def _on_diag(self, msg):
        super()._on_diag(msg)
        for s in msg.status:
            values = {kv.key: kv.value for kv in s.values}
            self.by_node[(s.name, values.get('node'))] = (s.hardware_id, values)

    def drain(self, quiet, timeout):
        """Spin until nothing arrived for ``quiet`` seconds (at most ``timeout``)."""
        end = time.monotonic() + timeout
        last, count = time.monotonic(), -1
        while time.monotonic() < end and time.monotonic() - last < quiet:
            self.spin(0.05)
            now = sum(len(v) for v in self.stamps.values()) + sum(
                len(v) for v in self.tags.values())
            if now != count:
                last, count = time.monotonic(), now


def _tag_stamp(label):
    from puma_fuzzy_ctc.wire import parse_stamp_tag
    return parse_stamp_tag(label)


def test_two_namespaced_arms_run_side_by_side_without_cross_talk(tmp_path, domain_id,
                                                                 procs, monkeypatch):
    scenarios = {'/arm1': 'step', '/arm2': 'ramp'}
    for ns in ARMS:
        tag = '_' + ns.strip('/')
        procs.append(start_node('reference', domain_id, tmp_path, namespace=ns, tag=tag,
                                args=(f'scenario:={scenarios[ns]}',)))
        procs.append(start_node('controller', domain_id, tmp_path, namespace=ns, tag=tag))
        # start condition: the controller and this test's watcher subscribed
        procs.append(start_node('plant', domain_id, tmp_path, namespace=ns, tag=tag,
                                args=('start_min_subscribers:=2',)))
    watcher = _Watcher(domain_id, monkeypatch)
    try:
        watcher.wait_for(lambda: all(len(watcher.tags[ns]) >= 300 for ns in ARMS), 180,
                         procs, 'both arms to close their loops')
        for ns, other in (ARMS, ARMS[::-1]):
            # the graph: each loop topic's endpoints are the arm's own nodes (and the watcher)
            for topic, pub, sub in (('joint_states', 'plant', 'controller'),
                                    ('effort_controller/commands', 'controller', 'plant'),
                                    ('reference/trajectory', 'reference', 'controller')):
                name = f'{ns}/{topic}'
                pubs, subs = _named_endpoints(watcher, name, procs)
                assert pubs == {(ns, pub)}, (name, pubs)
                assert (ns, sub) in subs and not any(n == other for n, _ in subs), subs
        # one /diagnostics for all: statuses named "<node>: <task>", told apart by node
        watcher.wait_for(lambda: all((s, f'{ns}/{n}') in watcher.by_node for ns in ARMS
                                     for s, n in ((PLANT_STATUS, 'plant'),
                                                  (CONTROLLER_STATUS, 'controller'))),
                         60, procs, 'diagnostics of both arms')
        # the controllers report at 1 Hz: the status first seen can predate their first
        # cycle, so wait (bounded) for one sent since their loops run
        watcher.wait_for(lambda: all(
            int(watcher.by_node[(CONTROLLER_STATUS, f'{ns}/controller')][1]['cycles']) > 0
            for ns in ARMS), 30, procs, 'controller diagnostics with cycles')
        for ns in ARMS:
            hw, values = watcher.by_node[(PLANT_STATUS, f'{ns}/plant')]
            assert hw == f'puma560_sim {ns}'
            assert values['running'] == 'True'
            hw, values = watcher.by_node[(CONTROLLER_STATUS, f'{ns}/controller')]
            assert hw == f'puma560 {ns}'
            assert int(values['cycles']) > 0
        # stop the loops, then take what is still queued (the watcher lags at 4 kHz)
        for proc in procs:
            stop_process(proc, grace=3.0, term_wait=3.0)
        watcher.drain(quiet=0.5, timeout=20)
        # nothing in the root namespace: every name followed the node's namespace
        assert not watcher.stamps[''] and not watcher.tags['']
        for ns, other in (ARMS, ARMS[::-1]):
            tags = [_tag_stamp(t) for t in watcher.tags[ns]]
            assert None not in tags
            # every command answers a state of its own arm, never one of the other arm. The
            # watcher cannot take 4 kHz without losing states, so beside exact matches the
            # check uses each plant's stamp grid: start + k ms, with a start (ns) of its own
            assert not set(tags) & watcher.stamps[other]
            assert any(t in watcher.stamps[ns] for t in tags)
            phase = {s % 1_000_000 for s in watcher.stamps[ns]}
            assert len(phase) == 1 and phase != {s % 1_000_000 for s in watcher.stamps[other]}
            assert {t % 1_000_000 for t in tags} == phase
    finally:
        watcher.close()
