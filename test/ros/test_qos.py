"""
The loop's subscriptions follow their publishers' reliability (best effort or reliable).

ros2_control's joint_state_broadcaster offers a reliable writer, but a sensor-style driver
may publish best effort, which a reliable reader never matches. The controller's state
subscription and the plant's command subscription are reliable while every publisher is,
and best effort as soon as one is (`puma_fuzzy_ctc.nodes.qos.AdaptiveSubscription`).
Domain ids from test/ros/harness.py's table; bounded waits.
"""

from rclpy.qos import ReliabilityPolicy

from harness import Probe, start_node


def _reliability(peer, topic, node):
    return {i.qos_profile.reliability for i in peer.node.get_subscriptions_info_by_topic(topic)
            if i.node_name == node}


def test_best_effort_state_publisher_feeds_the_controller(tmp_path, domain_id, procs,
                                                          monkeypatch):
    procs.append(start_node('controller', domain_id, tmp_path, args=('mode:=pd',)))
    peer = Probe(domain_id, monkeypatch, plant_states_only=True,
                 state_reliability=ReliabilityPolicy.BEST_EFFORT)
    cmds = peer.commands_on['effort_controller/commands']
    try:
        peer.publish_trajectory()
        # the controller re-subscribes best effort within its 1 s look at the offers
        peer.wait_for(lambda: _reliability(peer, '/joint_states', 'controller')
                      == {ReliabilityPolicy.BEST_EFFORT}, 30, procs, 'a best-effort reader')
        peer.wait_for(lambda: peer.state_pub.get_subscription_count() >= 1, 30, procs,
                      'the state publisher matched')
        stamps = []
        peer.wait_for(lambda: stamps.append(peer.publish_state()) or len(cmds) >= 20, 30,
                      procs, 'commands answering best-effort states')
        assert {tag for _, _, tag in cmds} <= set(stamps)
    finally:
        peer.close()


def test_best_effort_command_publisher_drives_the_plant(tmp_path, domain_id, procs,
                                                        monkeypatch):
    procs.append(start_node('plant', domain_id, tmp_path, args=('start_min_subscribers:=1',)))
    peer = Probe(domain_id, monkeypatch, plant_states_only=True,
                 command_reliability=ReliabilityPolicy.BEST_EFFORT)
    try:
        peer.wait_for(lambda: _reliability(peer, '/effort_controller/commands', 'plant')
                      == {ReliabilityPolicy.BEST_EFFORT}, 30, procs, 'a best-effort reader')
        peer.wait_for(lambda: peer.cmd_pub.get_subscription_count() >= 1 and peer.states,
                      30, procs, 'the plant running and matched')
        tau = (1.5, -2.5, 3.5)   # applied torque shows as the states' effort
        peer.wait_for(lambda: peer.publish_command(tau) or any(
            s.effort == tau for s in peer.states), 30, procs, 'the command applied')
    finally:
        peer.close()
