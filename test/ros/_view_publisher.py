"""
Stand-in for a running graph in the live view's test: 1 kHz states, diagnostics, the URDF.

Usage: python _view_publisher.py

Publishes ``/joint_states`` (joint_1..3, joint 1 moving) at up to 1 kHz, ``/diagnostics``
every 100 states and ``robot_description`` once (transient local), until SIGTERM or SIGINT.
"""

import signal
import time

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from puma_fuzzy_ctc.model.urdf import urdf_file


def main():
    stop = []
    rclpy.init()
    signal.signal(signal.SIGTERM, lambda s, f: stop.append(s))
    signal.signal(signal.SIGINT, lambda s, f: stop.append(s))
    node = Node('view_publisher')
    js_pub = node.create_publisher(JointState, '/joint_states', 10)
    diag_pub = node.create_publisher(DiagnosticArray, '/diagnostics', 10)
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    desc = node.create_publisher(String, '/robot_description', latched)
    desc.publish(String(data=urdf_file().read_text()))
    js = JointState(name=['joint_1', 'joint_2', 'joint_3'])
    i, t0 = 0, time.monotonic()
    while not stop:
        stamp = time.time_ns()
        js.header.stamp.sec, js.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        js.position = [1e-3 * (i % 3000), -0.5, 0.5]
        js.velocity = [1.0, 0.0, 0.0]
        js.effort = [0.0, 1.0, 2.0]
        js_pub.publish(js)
        if i % 100 == 0:
            d = DiagnosticArray()
            d.header.stamp = js.header.stamp
            d.status = [DiagnosticStatus(name='plant: timing', message='ok')]
            diag_pub.publish(d)
        i += 1
        delay = t0 + i * 1e-3 - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == '__main__':
    main()
