"""
Publish one large JointTrajectory on ``reference/trajectory`` from its own process.

Used by test_hostile_input.py: ``python _big_trajectory_publisher.py N_POINTS LINGER_S``
serialises a trajectory of N_POINTS points once, prints ``ready <bytes>`` when a
subscriber has matched, publishes it (raw bytes) on a line from stdin, prints
``published`` and keeps the writer alive for LINGER_S seconds so that the reliable
transfer completes. A separate process, so that the test's own node keeps publishing good
states undisturbed while the 6.4 MB message is written.
"""

import sys
import time

import rclpy
from rclpy.serialization import serialize_message
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from puma_fuzzy_ctc.nodes.qos import trajectory_qos
from puma_fuzzy_ctc.wire import DEFAULT_JOINTS, TRAJECTORY_TOPIC

__all__ = ['main']


def main():
    """Publish the trajectory as described in the module docstring."""
    n_points, linger = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node('big_trajectory_publisher')
    big = JointTrajectory(joint_names=list(DEFAULT_JOINTS))
    big.points = [JointTrajectoryPoint(positions=[0.1, -0.2, 0.3]) for _ in range(n_points)]
    raw = serialize_message(big)
    pub = node.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, trajectory_qos())
    end = time.monotonic() + 30.0
    while pub.get_subscription_count() < 1 and time.monotonic() < end:
        time.sleep(0.05)
    print('ready', len(raw), flush=True)
    sys.stdin.readline()
    pub.publish(raw)
    print('published', flush=True)
    time.sleep(linger)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == '__main__':
    main()
