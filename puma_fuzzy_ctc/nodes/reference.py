"""
The ``reference`` node: publishes the desired trajectory (step or ramp) once, latched.

The trajectory goes out as a ``trajectory_msgs/JointTrajectory`` on ``reference/trajectory``
(relative: it follows the node's namespace) with transient-local durability, so a
controller or recorder that starts later still gets it. Its points are the knots of
`puma_fuzzy_ctc.control.reference.Reference` (two points with the same ``time_from_start``
encode a step); its stamp is zero, meaning "starts with the first state the controller
uses it for" (the plant's first state in a run).

The node keeps no time, so it turns ``use_sim_time`` off if it is given (launch files give
it to every node in a lockstep run): rclpy's time source would otherwise take every
``/clock`` message, a wake-up of this process at each lockstep step while the controller
computes (docs/benchmarks.md: lockstep step p50 0.47-0.61 ms with it, 0.39-0.45 without).
"""

import sys

from rclpy.parameter import Parameter
from trajectory_msgs.msg import JointTrajectory

from puma_fuzzy_ctc.graph.schema import ReferenceConfig

from puma_fuzzy_ctc.wire import TRAJECTORY_TOPIC
from puma_fuzzy_ctc.nodes.convert import reference_to_trajectory
from puma_fuzzy_ctc.nodes.parameters import ConfiguredNode
from puma_fuzzy_ctc.nodes.qos import trajectory_qos
from puma_fuzzy_ctc.nodes.spin import main_for

__all__ = ['ReferenceNode', 'main']


class ReferenceNode(ConfiguredNode):
    """Publishes the scenario's reference knots."""

    CONFIG = ReferenceConfig

    def __init__(self):
        super().__init__('reference')
        if self.get_parameter('use_sim_time').value:  # no clock to follow (module docstring)
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
            self.get_logger().info('use_sim_time turned off: this node keeps no time')
        scenario = self.config.scenario_object()
        self._pub = self.create_publisher(JointTrajectory, TRAJECTORY_TOPIC, trajectory_qos())
        self.trajectory = reference_to_trajectory(scenario.reference, self.config.joints)
        self._pub.publish(self.trajectory)
        self.get_logger().info(f'published trajectory {scenario.name!r} ({scenario.kind}, '
                               f'{len(self.trajectory.points)} knots)')


def main(args=None):
    """Console script ``reference``."""
    return main_for(ReferenceNode, 'reference', args)


if __name__ == '__main__':
    sys.exit(main())
