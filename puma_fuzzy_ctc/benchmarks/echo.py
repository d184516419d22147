"""
A trivial echo node for the loop benchmark: the transport floor of the round trip.

It stands beside the controller: on every ``/joint_states`` it publishes the positions as a
``Float64MultiArray`` on ``/echo/commands`` with the same stamp label the controller uses,
and no computation. The plant times its replies (``probe_topic``) like commands, so the
controller's round trip and the echo's are measured in the same run by the same clock.
"""

import sys
from types import SimpleNamespace

from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from puma_fuzzy_ctc.graph.schema import EXECUTORS

from puma_fuzzy_ctc.wire import STATE_TOPIC, stamp_tag
from puma_fuzzy_ctc.nodes.convert import stamp_ns
from puma_fuzzy_ctc.nodes.qos import latest_qos, realtime_qos
from puma_fuzzy_ctc.nodes.spin import main_for

__all__ = ['EchoNode', 'main', 'ECHO_TOPIC']

ECHO_TOPIC = '/echo/commands'


class EchoNode(Node):
    """Echo each state's positions with its stamp label."""

    def __init__(self):
        super().__init__('echo')
        kind = self.declare_parameter('executor', 'events').value
        if kind not in EXECUTORS:
            kind = 'events'
        self.config = SimpleNamespace(executor=kind)
        self._msg = Float64MultiArray()
        self._msg.layout.dim = [MultiArrayDimension(label='', size=3, stride=3)]
        self._dim = self._msg.layout.dim[0]
        self._pub = self.create_publisher(Float64MultiArray, ECHO_TOPIC, realtime_qos())
        self.create_subscription(JointState, STATE_TOPIC, self._on_state, latest_qos())

    def _on_state(self, msg):
        p = msg.position
        self._msg.data = (p[0], p[1], p[2])
        self._dim.label = stamp_tag(stamp_ns(msg.header.stamp))
        self._pub.publish(self._msg)


def main(args=None):
    """Run the echo node until SIGINT/SIGTERM."""
    return main_for(EchoNode, 'echo', args)


if __name__ == '__main__':
    sys.exit(main())
