"""
URDF robot description of the PUMA-560, generated from the model's kinematics and limits.

The frames are Armstrong, Khatib and Burdick's (1986), Craig's modified Denavit-Hartenberg
ones, exactly as the closed-form dynamics (`puma_fuzzy_ctc.model.dynamics`) uses them: joint
i sits at ``Rx(alpha_{i-1}) Tx(a_{i-1})`` from frame i-1, turns about its own z axis and
is followed by ``Tz(d_i)``. In URDF that is a joint ``origin`` of
``xyz = (a_{i-1}, -d_i sin alpha_{i-1}, d_i cos alpha_{i-1})``, ``rpy = (alpha_{i-1}, 0, 0)``
and ``axis = (0, 0, 1)``; each link frame is the modified-DH frame i. Joints 1-3 are
revolute with the limits of `puma_fuzzy_ctc.model.limits`; the wrist joints 4-6 are fixed
at zero (the model locks the wrist). The installed file is ``urdf/puma560.urdf``
(``scripts/make_urdf.py`` writes it; a test checks it equals `urdf_text`).

Link parameters (masses, centres of mass in the link frame, inertias about the centre of
mass, axes of the link frame) are those of Armstrong, Khatib and Burdick (1986), Tables
A1 and 4-6, as P. Corke's Robotics Toolbox for MATLAB lists them in ``mdl_puma560akb.m``,
with three changes, all explained in docs/urdf.md:

- link 3's Izz is 0.086 kg m^2 as Armstrong et al. give it (``mdl_puma560akb.m`` has
  0.066, a copy of its Ixx; the fitted constant I6 = 0.333 needs about 0.085);
- Armstrong's link-3 moments (0.066, 0.0125, 0.086) violate the triangle inequality
  (Ixx + Iyy >= Izz) that a rigid body and physics engines require. 0.01 kg m^2 is added to
  link 3's Ixx and Iyy and taken from link 1's Izz: joint 3's axis is parallel to joint 2's
  and normal to the waist axis, so this adds exactly 1/2 * 0.01 * q1'^2 to link 3's kinetic
  energy and removes the same from link 1's; the dynamics of the three joints are unchanged.
- link 1's Izz (0.34 -> 0.002) and link 2's Ixx (0.13 -> 0.352), the two moments that enter
  only the waist inertia a11, are fitted so that a11 is the closed form's (Armstrong's
  lumped I1 and I3, which disagree with their own link table by 0.12 + 0.22 cos^2(q2)
  kg m^2): the URDF describes the arm the controller's model and the closed-form plant
  describe. `MEASURED_MOMENTS` keeps the link table's values (``urdf_text(measured=True)``).

Armstrong et al. did not measure link 1's mass (``mdl_puma560akb.m`` lists 0). Physics
engines refuse a moving body without mass (MuJoCo: "mass and inertia of moving bodies must
be larger than mjMINVAL"), so link 1 gets `LINK1_MASS` (our choice) with its centre of mass
on the waist axis (frame 1's origin): a mass on the axis of the only joint that moves it,
which is vertical, enters neither A(q) nor G(q). Its Ixx and Iyy are placeholders that keep
its tensor valid (only Izz enters). The motor inertias Im1..Im6 are not link
properties and cannot be written in URDF (a rigid-body library adds them as ``armature``).
The base link is the mounting surface, 0.672 m below the shoulder (Corke's Robotics Toolbox
for Python, ``models.DH.Puma560``); the height changes neither A(q) nor G(q).
"""

import math
from pathlib import Path

from puma_fuzzy_ctc.model.hardware import Hardware, gazebo_lines, ros2_control_lines
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS, TORQUE_LIMITS, VELOCITY_LIMITS
from puma_fuzzy_ctc.wire import DEFAULT_JOINTS

__all__ = ['ROBOT_NAME', 'JOINTS', 'LINKS', 'LINK1_MASS', 'MEASURED_MOMENTS', 'BASE_HEIGHT',
           'DEFAULT_HARDWARE_PLUGIN', 'urdf_text', 'urdf_file', 'write_urdf']

ROBOT_NAME = 'puma560'
#: Names of the actuated joints (the wire contract's joint names).
JOINTS = DEFAULT_JOINTS
#: Height of the shoulder (joint 2's axis, frame 1's origin) above the mounting surface, m.
BASE_HEIGHT = 0.672
#: The stock ros2_control hardware plugin for tests; a real driver names its own.
DEFAULT_HARDWARE_PLUGIN = Hardware().plugin

_HALF_PI = math.pi / 2.0
#: Link 1's mass, kg (our choice: not measured by Armstrong et al.; any positive value on
#: the waist axis leaves A(q) and G(q) unchanged). 13 kg is of the order of the waist
#: casting's, so that a physics engine's contact or base-reaction figures are not absurd.
LINK1_MASS = 13.0

#: One row per link 1..6: modified-DH ``(alpha_{i-1}, a_{i-1}, d_i)`` (rad, m, m), mass (kg),
#: centre of mass in link frame i (m), principal moments about the centre of mass along the
#: link frame's axes ``(Ixx, Iyy, Izz)`` (kg m^2), and simple visual geometry.
LINKS = (
    dict(dh=(0.0, 0.0, 0.0), mass=LINK1_MASS, com=(0.0, 0.0, 0.0),
         inertia=(0.17, 0.17, 0.002),
         visual=('cylinder', 0.09, 0.20, (0.0, 0.0, -0.10), (0.0, 0.0, 0.0))),
    dict(dh=(-_HALF_PI, 0.0, 0.2435), mass=17.4, com=(0.068, 0.006, -0.016),
         inertia=(0.352, 0.524, 0.539),
         visual=('box', (0.5318, 0.12, 0.10), None, (0.2159, 0.0, 0.0), (0.0, 0.0, 0.0))),
    dict(dh=(0.0, 0.4318, -0.0934), mass=4.8, com=(0.0, -0.070, 0.014),
         inertia=(0.076, 0.0225, 0.086),
         visual=('box', (0.09, 0.50, 0.08), None, (-0.0203, -0.19, 0.0), (0.0, 0.0, 0.0))),
    dict(dh=(_HALF_PI, -0.0203, 0.4331), mass=0.82, com=(0.0, 0.0, -0.019),
         inertia=(1.8e-3, 1.8e-3, 1.3e-3),
         visual=('cylinder', 0.035, 0.06, (0.0, 0.0, -0.03), (0.0, 0.0, 0.0))),
    dict(dh=(-_HALF_PI, 0.0, 0.0), mass=0.34, com=(0.0, 0.0, 0.0),
         inertia=(0.3e-3, 0.3e-3, 0.4e-3),
         visual=('cylinder', 0.03, 0.05, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))),
    dict(dh=(_HALF_PI, 0.0, 0.0), mass=0.09, com=(0.0, 0.0, 0.032),
         inertia=(0.15e-3, 0.15e-3, 0.04e-3),
         visual=('cylinder', 0.025, 0.04, (0.0, 0.0, 0.04), (0.0, 0.0, 0.0))),
)

#: Link number -> the principal moments of the link table (Armstrong et al., link 1's Izz
#: less the 0.01 moved to link 3), where `LINKS` has the two moments fitted to a11:
#: link 1's Izz and link 2's Ixx enter no entry of A(q) but a11 (docs/urdf.md).
MEASURED_MOMENTS = {1: (0.17, 0.17, 0.34), 2: (0.13, 0.524, 0.539)}


def _num(x):
    """Format a float for the XML: full precision, no ``-0``, cos(pi/2) residues as 0."""
    x = float(x)
    if abs(x) < 1e-12:
        return '0'
    return repr(x)


def _vec(values):
    return ' '.join(_num(v) for v in values)


def _joint_origin(alpha, a, d):
    """URDF origin (xyz, rpy) of a modified-DH joint ``Rx(alpha) Tx(a) Rz(q) Tz(d)``."""
    return (a, -d * math.sin(alpha), d * math.cos(alpha)), (alpha, 0.0, 0.0)


def _visual(spec):
    kind, size, length, xyz, rpy = spec
    if kind == 'box':
        geometry = f'<box size="{_vec(size)}"/>'
    else:
        geometry = f'<cylinder radius="{_num(size)}" length="{_num(length)}"/>'
    return [
        '    <visual>',
        f'      <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>',
        f'      <geometry>{geometry}</geometry>',
        '      <material name="puma_grey"/>',
        '    </visual>',
    ]


def _link(name, row):
    ixx, iyy, izz = row['inertia']
    lines = [f'  <link name="{name}">']
    lines += _visual(row['visual'])
    lines += [
        '    <inertial>',
        f'      <origin xyz="{_vec(row["com"])}" rpy="0 0 0"/>',
        f'      <mass value="{_num(row["mass"])}"/>',
        f'      <inertia ixx="{_num(ixx)}" ixy="0" ixz="0" iyy="{_num(iyy)}" iyz="0" '
        f'izz="{_num(izz)}"/>',
        '    </inertial>',
        '  </link>',
    ]
    return lines


def _joint(index, parent, child, row, limits):
    xyz, rpy = _joint_origin(*row['dh'])
    if index == 1:
        xyz = (xyz[0], xyz[1], xyz[2] + BASE_HEIGHT)
    name = f'joint_{index}'
    kind = 'revolute' if limits is not None else 'fixed'
    lines = [f'  <joint name="{name}" type="{kind}">',
             f'    <parent link="{parent}"/>',
             f'    <child link="{child}"/>',
             f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>']
    if limits is not None:
        (lower, upper), velocity, effort = limits
        lines += ['    <axis xyz="0 0 1"/>',
                  f'    <limit lower="{_num(lower)}" upper="{_num(upper)}" '
                  f'velocity="{_num(velocity)}" effort="{_num(effort)}"/>']
    lines.append('  </joint>')
    return lines


def urdf_text(hardware_plugin=DEFAULT_HARDWARE_PLUGIN, hardware=None, measured=False):
    """
    Return the PUMA-560 URDF as text (the content of ``urdf/puma560.urdf``).

    Parameters
    ----------
    hardware_plugin : str
        The ``<ros2_control>`` hardware plugin (default the stock mock system), with no
        parameters; ignored when ``hardware`` is given.
    hardware : puma_fuzzy_ctc.model.hardware.Hardware, optional
        The plugin and its parameters (`puma_fuzzy_ctc.model.hardware.hardware_preset`).
    measured : bool
        Write the link table's `MEASURED_MOMENTS` instead of the two moments fitted to the
        closed form's a11 (a waist up to 0.35 kg m^2 heavier; for comparisons only).

    Returns
    -------
    str
        The XML document, deterministic (the same text for the same inputs).

    """
    lines = ['<?xml version="1.0"?>',
             '<!-- Generated by scripts/make_urdf.py from puma_fuzzy_ctc/model/urdf.py and',
             '     puma_fuzzy_ctc/model/limits.py; do not edit by hand. PUMA-560, modified-DH',
             '     frames of Armstrong, Khatib and Burdick (1986), wrist locked. -->',
             f'<robot name="{ROBOT_NAME}">',
             '  <material name="puma_grey"><color rgba="0.75 0.75 0.72 1"/></material>',
             '  <link name="base_link">',
             '    <visual>',
             '      <origin xyz="0 0 0.286" rpy="0 0 0"/>',
             '      <geometry><cylinder radius="0.1" length="0.572"/></geometry>',
             '      <material name="puma_grey"/>',
             '    </visual>',
             '  </link>']
    parent = 'base_link'
    for i, row in enumerate(LINKS, start=1):
        child = f'link_{i}'
        limits = None
        if i <= len(JOINTS):
            limits = (POSITION_LIMITS[i - 1], VELOCITY_LIMITS[i - 1], TORQUE_LIMITS[i - 1])
        if measured and i in MEASURED_MOMENTS:
            row = dict(row, inertia=MEASURED_MOMENTS[i])
        lines += _link(child, row)
        lines += _joint(i, parent, child, row, limits)
        parent = child
    if hardware is None:
        hardware = Hardware(hardware_plugin)
    lines += ros2_control_lines(f'{ROBOT_NAME}_system', JOINTS, hardware)
    lines += gazebo_lines(hardware)
    lines.append('</robot>')
    return '\n'.join(lines) + '\n'


def urdf_file():
    """Path of ``puma560.urdf`` beside the package's config directory (source or share)."""
    from puma_fuzzy_ctc.resources import config_dir
    return config_dir().parent / 'urdf' / f'{ROBOT_NAME}.urdf'


def write_urdf(path, hardware=None):
    """Write `urdf_text` (with ``hardware``, default the mock) to ``path``; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(urdf_text(hardware=hardware))
    return path
