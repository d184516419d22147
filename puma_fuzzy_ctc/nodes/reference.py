"""
The ``reference`` node: publishes the desired trajectory (step or ramp) once, latched.

The trajectory goes out as a ``trajectory_msgs/JointTrajectory`` on ``reference/trajectory``
(relative: it follows the node's namespace) with transient-local durability, so a
controller or recorder that starts later still gets it. Its points are the knots of
`puma_fuzzy_ctc.control.reference.Reference` (two points with the same ``time_from_start``
encode a step); its stamp is zero, meaning "starts with the first state the controller
uses it for" (the plant's first state in a run).

With ``approach`` (the hardware profile, config/puma560_hardware.yaml) the node first waits
for one ``joint_states`` message (best effort: it matches any driver's writer), maps it to
model angles with ``joint_offsets``/``joint_signs`` (the controller's), and publishes the
approach from that pose to the scenario's target (`puma_fuzzy_ctc.control.approach`)
without its first knot: the first point's ``time_from_start`` is > 0, so the controller
starts it from the pose it measures when activated (joint_trajectory_controller's
convention, `puma_fuzzy_ctc.control.reference.anchored`). A state lacking a joint or with
a non-finite position is skipped (with a throttled warning).

The node keeps no time, so it turns ``use_sim_time`` off if it is given (launch files give
it to every node in a lockstep run): rclpy's time source would otherwise take every
``/clock`` message, a wake-up of this process at each lockstep step while the controller
computes (docs/benchmarks.md: lockstep step p50 0.47-0.61 ms with it, 0.39-0.45 without).
"""

import math
import sys

import numpy as np
from rclpy.parameter import Parameter
from rclpy.qos import qos_profile_sensor_data
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from puma_fuzzy_ctc.control.approach import approach_knots, plan_approach
from puma_fuzzy_ctc.control.joint_map import JointMap
from puma_fuzzy_ctc.graph.schema import ReferenceConfig

from puma_fuzzy_ctc.wire import STATE_TOPIC, TRAJECTORY_TOPIC
from puma_fuzzy_ctc.nodes._common import (ConfiguredNode, main_for, reference_to_trajectory,
                                          trajectory_qos)

__all__ = ['ReferenceNode', 'main']


class ReferenceNode(ConfiguredNode):
    """Publishes the scenario's reference knots."""

    CONFIG = ReferenceConfig

    def __init__(self):
        super().__init__('reference')
        if self.get_parameter('use_sim_time').value:  # no clock to follow (module docstring)
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
            self.get_logger().info('use_sim_time turned off: this node keeps no time')
        self.scenario = self.config.scenario_object()
        self._pub = self.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, trajectory_qos())
        self.trajectory = None
        if self.config.approach:
            self._map = JointMap(self.config.joint_offsets, self.config.joint_signs)
            self._state_sub = self.create_subscription(JointState, STATE_TOPIC, self._on_state,
                                                       qos_profile_sensor_data)
            self.get_logger().info('approach: waiting for the first joint_states')
            return
        self._publish(self.scenario.reference, f'{self.scenario.kind}')

    def _publish(self, reference, what):
        self.trajectory = reference_to_trajectory(reference, self.config.joints)
        self._pub.publish(self.trajectory)
        self.get_logger().info(f'published trajectory {self.scenario.name!r} ({what}, '
                               f'{len(self.trajectory.points)} knots)')

    def _on_state(self, msg):
        """Plan the approach from the first usable state, publish it, stop listening."""
        if self.trajectory is not None:
            return
        names = list(msg.name)
        joints = self.config.joints
        if not all(names.count(j) == 1 for j in joints) or len(msg.position) != len(names):
            self.get_logger().warning(f'joint_states {names} do not name each of '
                                      f'{list(joints)} once with a position: skipped',
                                      throttle_duration_sec=1.0)
            return
        q_driver = [msg.position[names.index(j)] for j in joints]
        if not all(math.isfinite(x) for x in q_driver):
            self.get_logger().warning(f'joint_states position {q_driver} is not finite: '
                                      'skipped', throttle_duration_sec=1.0)
            return
        q0 = self._map.positions(q_driver)
        target = self.scenario.reference.positions[-1]
        plan = plan_approach(q0, target, self.config.approach_acceleration)
        self._publish(approach_knots(plan), f'approach from {np.round(q0, 4).tolist()} to '
                      f'{target.tolist()} in {plan.times[-1]:.3f} s')
        self.destroy_subscription(self._state_sub)


def main(args=None):
    """Console script ``reference``."""
    return main_for(ReferenceNode, 'reference', args)


if __name__ == '__main__':
    sys.exit(main())
