"""
The controller's live state stream, like the joint trajectory controller's ``~/controller_state``.

control_msgs is not available here, so the stream is three ``sensor_msgs/JointState``
topics under the controller's private namespace, one message each per published cycle,
all stamped with the stamp of the state the cycle answered and named in ``joints`` order:

- ``~/controller_state/reference``: ``position`` r, ``velocity`` r' (JTC: ``reference``);
- ``~/controller_state/error``: ``position`` r - q, ``velocity`` r' - q' (JTC: ``error``,
  reference minus feedback);
- ``~/controller_state/output``: ``effort`` the torque command as sent (JTC: ``output``).

JTC's ``feedback`` is ``joint_states`` itself. Reference and error are in the model's
angles (those of the desired trajectory); with ``joint_signs`` the output carries the signs,
as the command does. The stream is decimated in stamp time to ``controller_state_rate_hz``
(default 100 Hz; 0: off), so a lockstep run publishes the same cycles every time. The
messages go out as CDR bytes (`puma_fuzzy_ctc.bags.codec`): three message objects took
about 200 us of the thread that answers the states.
"""

from sensor_msgs.msg import JointState

from puma_fuzzy_ctc.bags.codec import JointStateEncoder
from puma_fuzzy_ctc.nodes.qos import realtime_qos
from puma_fuzzy_ctc.wire import CONTROLLER_STATE_PARTS, CONTROLLER_STATE_PREFIX

__all__ = ['ControllerStatePublisher']


class ControllerStatePublisher:
    """Publishes reference, error and output of one cycle in ``rate_hz`` (stamp time)."""

    def __init__(self, node, joints, rate_hz):
        self._node = node
        self._period_ns = int(round(1e9 / rate_hz)) if rate_hz > 0 else 0
        self._next = None
        self._pubs = {}
        self.published = 0
        if not self._period_ns:
            return
        for part in CONTROLLER_STATE_PARTS:
            self._pubs[part] = node.create_publisher(
                JointState, f'~/{CONTROLLER_STATE_PREFIX}/{part}', realtime_qos())
        n = len(joints)
        # reference and error: position and velocity; output: effort
        self._with_pv = JointStateEncoder(list(joints), (n, n, 0))
        self._with_effort = JointStateEncoder(list(joints), (0, 0, n))

    def maybe_publish(self, stamp_ns, q, qd, r, rd, tau):
        """Publish this cycle's reference, error and output (stamped ``stamp_ns``) if due."""
        if not self._period_ns or (self._next is not None and stamp_ns < self._next):
            return
        # the next due stamp; after a pause (a restarted clock) it starts again from here
        self._next = stamp_ns + self._period_ns
        ref, err, out = (self._pubs[p] for p in CONTROLLER_STATE_PARTS)
        ref.publish(self._with_pv.encode(stamp_ns, r, rd))
        err.publish(self._with_pv.encode(stamp_ns, [a - b for a, b in zip(r, q)],
                                         [a - b for a, b in zip(rd, qd)]))
        out.publish(self._with_effort.encode(stamp_ns, effort=tau))
        self.published += 1

    def restart(self):
        """Publish the next cycle (after an activation)."""
        self._next = None

    def destroy(self):
        """Destroy the publishers."""
        for pub in self._pubs.values():
            self._node.destroy_publisher(pub)
        self._pubs = {}
        self._period_ns = 0
