"""
Forward kinematics of a URDF tree: each joint's transform, vectorised over time.

What robot_state_publisher computes from a URDF and ``joint_states``, without ROS: for a
joint with origin ``(xyz, rpy)`` and axis ``a`` at position ``q`` the child link's frame is
``T(xyz) R(rpy) R(a, q)`` in the parent link's (revolute and continuous) or
``T(xyz) R(rpy) T(a q)`` (prismatic); a fixed joint is its origin alone. URDF's ``rpy`` are
fixed-axis roll, pitch, yaw: ``R = Rz(yaw) Ry(pitch) Rx(roll)``. Rotations are unit
quaternions ``(x, y, z, w)`` as geometry_msgs has them. Only numpy and the standard
library: the bag exporter runs it on machines without ROS.
"""

import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from puma_fuzzy_ctc.errors import UserError

__all__ = ['UrdfJoint', 'Kinematics', 'quat_multiply', 'quat_from_rpy', 'quat_to_matrix']

_MOVING = ('revolute', 'continuous', 'prismatic')
_TYPES = _MOVING + ('fixed',)


def quat_multiply(a, b):
    """Return the Hamilton product ``a b`` of quaternions ``(..., 4)`` in ``(x, y, z, w)``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz], axis=-1)


def _axis_angle(axis, angle):
    """Quaternions ``(N, 4)`` of rotations by ``angle`` (N,) about the unit ``axis``."""
    half = 0.5 * np.asarray(angle, dtype=float)
    return np.concatenate([np.sin(half)[:, None] * axis[None, :], np.cos(half)[:, None]],
                          axis=1)


def quat_from_rpy(rpy):
    """Return the quaternion ``(4,)`` of URDF's fixed-axis ``rpy``: Rz(y) Ry(p) Rx(r)."""
    r, p, y = (np.array([v]) for v in rpy)
    qx = _axis_angle(np.array([1.0, 0.0, 0.0]), r)
    qy = _axis_angle(np.array([0.0, 1.0, 0.0]), p)
    qz = _axis_angle(np.array([0.0, 0.0, 1.0]), y)
    return quat_multiply(qz, quat_multiply(qy, qx))[0]


def quat_to_matrix(quat):
    """Return the rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)``."""
    x, y, z, w = np.moveaxis(np.asarray(quat, dtype=float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], axis=-2)


def _rotate(quat, vec):
    """Rotate vectors ``(N, 3)`` by quaternions ``(N, 4)`` (or one of each, broadcast)."""
    return np.einsum('...ij,...j->...i', quat_to_matrix(quat), vec)


@dataclass(frozen=True)
class UrdfJoint:
    """
    One URDF joint: what its transform needs.

    Attributes
    ----------
    name, type, parent, child : str
        ``type`` is one of revolute, continuous, prismatic, fixed.
    xyz : tuple of float
        The origin's translation in the parent link's frame, m.
    rotation : tuple of float
        The origin's rotation as a quaternion ``(x, y, z, w)``.
    axis : tuple of float
        Unit axis in the child's (joint) frame.

    """

    name: str
    type: str
    parent: str
    child: str
    xyz: tuple
    rotation: tuple
    axis: tuple


def _floats(element, attr, default, what):
    text = element.get(attr) if element is not None else None
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        values = ()
    if len(values) != 3 or not np.all(np.isfinite(values)):
        raise UserError(f'URDF {what}: {attr}="{text}" is not three finite numbers; '
                        'fix the robot description')
    return values


def _parse_joint(el):
    name, kind = el.get('name'), el.get('type')
    if kind not in _TYPES:
        raise UserError(f'URDF joint {name!r} has type {kind!r}; forward kinematics handles '
                        f'{", ".join(_TYPES)} joints only')
    parent, child = el.find('parent'), el.find('child')
    if parent is None or child is None:
        raise UserError(f'URDF joint {name!r} lacks its parent or child link; fix the '
                        'robot description')
    origin = el.find('origin')
    xyz = _floats(origin, 'xyz', (0.0, 0.0, 0.0), f'joint {name!r} origin')
    rpy = _floats(origin, 'rpy', (0.0, 0.0, 0.0), f'joint {name!r} origin')
    axis = np.array(_floats(el.find('axis'), 'xyz', (1.0, 0.0, 0.0), f'joint {name!r} axis'))
    norm = np.linalg.norm(axis)
    if kind in _MOVING and norm == 0:
        raise UserError(f'URDF joint {name!r} has a zero axis; fix the robot description')
    return UrdfJoint(name, kind, parent.get('link'), child.get('link'), xyz,
                     tuple(quat_from_rpy(rpy)), tuple(axis / (norm or 1.0)))


class Kinematics:
    """
    A URDF's kinematic tree: joint transforms (as /tf has them) and link poses.

    Parameters
    ----------
    joints : sequence of UrdfJoint
        In any order; they must form one tree (each link the child of one joint at most).

    """

    def __init__(self, joints):
        children = [j.child for j in joints]
        if len(set(children)) != len(children):
            raise UserError('URDF: a link is the child of two joints; fix the robot '
                            'description')
        by_child = {j.child: j for j in joints}
        roots = {j.parent for j in joints} - set(by_child)
        if len(roots) != 1 and joints:
            raise UserError(f'URDF: the joints do not form one tree (roots {sorted(roots)}); '
                            'fix the robot description')
        self.root = roots.pop() if joints else None
        ordered, known = [], {self.root}
        pending = list(joints)
        while pending:   # parents before children, so link poses compose in one pass
            ready = [j for j in pending if j.parent in known]
            if not ready:
                raise UserError('URDF: the joints contain a loop; fix the robot description')
            ordered += ready
            known |= {j.child for j in ready}
            pending = [j for j in pending if j.child not in known]
        self.joints = tuple(ordered)
        #: Names of the joints that move (revolute, continuous, prismatic), in tree order.
        self.moving = tuple(j.name for j in self.joints if j.type in _MOVING)
        self.fixed = tuple(j for j in self.joints if j.type == 'fixed')

    @classmethod
    def from_urdf(cls, text):
        """Return the kinematics of the URDF document ``text`` (str)."""
        try:
            root = ET.fromstring(text)
        except ET.ParseError as exc:
            raise UserError(f'the robot description is not valid XML ({exc}); give a URDF '
                            'file') from None
        if root.tag != 'robot':
            raise UserError(f'the robot description\'s root element is <{root.tag}>, not '
                            '<robot>; give a URDF file')
        # direct children only: ros2_control's <joint> elements are not kinematic joints
        return cls([_parse_joint(el) for el in root.findall('joint')])

    @classmethod
    def from_file(cls, path):
        """Return the kinematics of the URDF file ``path``."""
        with open(path, encoding='utf-8') as fh:
            return cls.from_urdf(fh.read())

    def _positions(self, positions):
        """Map each moving joint to its positions (N,) from a dict of name -> array."""
        missing = [n for n in self.moving if n not in positions]
        if missing:
            raise UserError(f'no positions for the URDF joints {", ".join(missing)}; the '
                            f'joint names must be the URDF\'s ({", ".join(self.moving)})')
        out = {n: np.atleast_1d(np.asarray(positions[n], dtype=float)) for n in self.moving}
        sizes = {v.shape for v in out.values()}
        if len(sizes) > 1 or any(len(s) != 1 for s in sizes):
            raise UserError(f'joint positions must be 1-D arrays of one length; got shapes '
                            f'{sorted(sizes)}')
        return out

    def joint_transforms(self, positions):
        """
        Return each moving joint's transform, parent link to child link, at ``positions``.

        Parameters
        ----------
        positions : dict of str to array_like, shape (N,)
            Position of every moving joint (rad or m) at N instants; extra names are ignored.

        Returns
        -------
        dict of str to (ndarray (N, 3), ndarray (N, 4))
            Joint name to translation (m) and rotation quaternion ``(x, y, z, w)``.

        """
        q = self._positions(positions)
        out = {}
        for j in self.joints:
            if j.type == 'fixed':
                continue
            qj = q[j.name]
            rot0 = np.broadcast_to(np.array(j.rotation), (qj.size, 4))
            xyz = np.broadcast_to(np.array(j.xyz), (qj.size, 3))
            axis = np.array(j.axis)
            if j.type == 'prismatic':
                out[j.name] = (xyz + _rotate(rot0, qj[:, None] * axis), rot0.copy())
            else:
                out[j.name] = (xyz.copy(), quat_multiply(rot0, _axis_angle(axis, qj)))
        return out

    def static_transforms(self):
        """Return each fixed joint's transform: ``{name: (xyz (3,), quaternion (4,))}``."""
        return {j.name: (np.array(j.xyz), np.array(j.rotation)) for j in self.fixed}

    def link_poses(self, positions):
        """
        Return each link's pose in the root link's frame at ``positions``.

        Returns
        -------
        dict of str to ndarray, shape (N, 4, 4)
            Link name to homogeneous transforms (the root link's is the identity).

        """
        moving = self.joint_transforms(positions)
        n = next(iter(moving.values()))[0].shape[0] if moving else 1
        static = self.static_transforms()
        poses = {self.root: np.broadcast_to(np.eye(4), (n, 4, 4))}
        for j in self.joints:
            xyz, quat = moving[j.name] if j.name in moving else static[j.name]
            local = np.zeros((n, 4, 4))
            local[:, :3, :3] = quat_to_matrix(quat)
            local[:, :3, 3] = xyz
            local[:, 3, 3] = 1.0
            poses[j.child] = poses[j.parent] @ local
        return poses
