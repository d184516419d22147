"""
Conversions between the core's objects and ROS messages.

Trajectories (`puma_fuzzy_ctc.control.reference.Reference` <-> JointTrajectory), stamps,
diagnostics (the one-status DiagnosticArray every node publishes on ``/diagnostics``), and
the message class of a type name.
"""

import importlib

import numpy as np
from builtin_interfaces.msg import Duration
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from puma_fuzzy_ctc.control.reference import Reference
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.bags.codec import encode_diagnostic_array
from puma_fuzzy_ctc.wire import status_name

__all__ = ['reference_to_trajectory', 'trajectory_to_reference', 'stamp_ns',
           'diagnostic_array', 'hardware_id', 'message_class']


def message_class(msgtype):
    """Return the rclpy message class of ``'pkg/msg/Name'``."""
    pkg, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{pkg}.{kind}'), name)


def stamp_ns(stamp):
    """Return a builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def reference_to_trajectory(reference, joints, stamp=None):
    """
    Return a JointTrajectory carrying the knots of ``reference`` (two points at one time = step).

    ``stamp`` (builtin_interfaces/Time) is the trajectory's start; zero (the default) means
    "starts with the first state the controller uses it for" (the JointTrajectory
    convention for "now").
    """
    msg = JointTrajectory()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.joint_names = list(joints)
    for t, pos in zip(reference.times.tolist(), reference.positions.tolist()):
        ns = int(round(t * 1e9))
        point = JointTrajectoryPoint(positions=[float(x) for x in pos],
                                     time_from_start=Duration(sec=ns // 1_000_000_000,
                                                              nanosec=ns % 1_000_000_000))
        msg.points.append(point)
    return msg


def trajectory_to_reference(msg, joints):
    """
    Return ``(Reference, start_ns)`` from a JointTrajectory, columns matched by joint name.

    Raises
    ------
    ValueError
        If a joint is missing or the knots are not a valid reference.

    """
    names = list(msg.joint_names)
    if not all(names.count(j) == 1 for j in joints):
        raise UserError(f'trajectory joints {names} do not name each of {list(joints)} '
                        f'exactly once')
    cols = [names.index(j) for j in joints]
    if not msg.points or any(len(p.positions) != len(names) for p in msg.points):
        raise UserError(f'trajectory needs at least one point, each with {len(names)} '
                        f'positions (one per joint name)')
    times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
    pos = [[p.positions[c] for c in cols] for p in msg.points]
    return Reference(times, np.array(pos, dtype=float).reshape(-1, 3)), stamp_ns(
        msg.header.stamp)


def hardware_id(node, device):
    """
    ``device``, or ``'<device> <namespace>'`` for a node outside the root namespace.

    Every node publishes on the one absolute ``/diagnostics``; two arms in two namespaces
    have statuses of the same name (``"plant: timing"``), told apart by this id.
    """
    ns = node.get_namespace()
    return device if ns == '/' else f'{device} {ns}'


def diagnostic_array(node, task, level, message, values, device, stamp):
    """
    Return a one-status DiagnosticArray as diagnostic_updater writes it, serialized.

    The status is named ``"<node name>: <task>"``; its values start with ``node`` (the
    fully qualified node name), then ``values`` (floats with 6 significant digits).
    ``level`` is a ``DiagnosticStatus`` level (its byte or an int), ``stamp`` integer ns
    or a ``builtin_interfaces/Time``. The bytes (`puma_fuzzy_ctc.bags.codec`) go to
    ``Publisher.publish`` as they are: building the message objects took 280 us for the
    plant's 60 values, in a thread the 1 kHz loop shares.
    """
    if not isinstance(stamp, int):
        stamp = stamp.sec * 1_000_000_000 + stamp.nanosec
    if isinstance(level, bytes):
        level = level[0]
    pairs = [('node', node.get_fully_qualified_name())]
    pairs += [(k, f'{v:.6g}' if isinstance(v, float) else str(v)) for k, v in values.items()]
    return encode_diagnostic_array(stamp, level, status_name(node.get_name(), task), message,
                                   hardware_id(node, device), pairs)
