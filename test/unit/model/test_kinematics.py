"""
Forward kinematics from the URDF against an independent library (Pinocchio).

Pinocchio reads the same URDF file and computes every link frame's placement; ours must
agree within 1e-9 m and 1e-9 rad (both are double-precision compositions of a few
rotations: their difference is rounding, about 1e-15). A second URDF with prismatic and
continuous joints, oblique axes and all three rpy angles exercises what the PUMA's does not.
"""

import numpy as np
import pinocchio
import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.kinematics import Kinematics, quat_to_matrix
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS
from puma_fuzzy_ctc.model.urdf import urdf_file

SEED = 24
N = 200
TOL_M = 1e-9
TOL_RAD = 1e-9

OBLIQUE = """<robot name="oblique">
  <link name="root"/><link name="a"/><link name="b"/><link name="c"/><link name="d"/>
  <joint name="j1" type="continuous"><parent link="root"/><child link="a"/>
    <origin xyz="0.1 -0.2 0.3" rpy="0.3 -0.7 1.1"/><axis xyz="1 2 3"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <origin xyz="0 0.5 0" rpy="-1.2 0.4 0.2"/><axis xyz="0 -1 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j3" type="fixed"><parent link="b"/><child link="c"/>
    <origin xyz="0.05 0 -0.1" rpy="0.9 0.1 -2.0"/></joint>
  <joint name="j4" type="revolute"><parent link="a"/><child link="d"/>
    <origin xyz="-0.3 0 0.2" rpy="0 1.5 0"/><axis xyz="0.6 0 -0.8"/>
    <limit lower="-3" upper="3" effort="1" velocity="1"/></joint>
</robot>"""


def _angle(r_a, r_b):
    """Rotation angle (rad) of r_a^T r_b, per sample: 0 where the rotations agree."""
    rel = np.einsum('nji,njk->nik', r_a, r_b)
    cos = np.clip((np.trace(rel, axis1=1, axis2=2) - 1.0) / 2.0, -1.0, 1.0)
    # arccos is ill-conditioned near 0; the skew part's norm gives the small angle exactly
    skew = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0],
                     rel[:, 1, 0] - rel[:, 0, 1]], axis=1)
    return np.arctan2(np.linalg.norm(skew, axis=1) / 2.0, cos)


def _pin_placements(model, q_rows, links):
    """Pinocchio's pose of each link frame (N, 4, 4) at the configurations ``q_rows``."""
    data = model.createData()
    out = {name: [] for name in links}
    for q in q_rows:
        pinocchio.framesForwardKinematics(model, data, q)
        for name in links:
            out[name].append(data.oMf[model.getFrameId(name)].homogeneous)
    return {k: np.array(v) for k, v in out.items()}


def _compare(ours, theirs):
    for name, pose in theirs.items():
        dp = np.abs(ours[name][:, :3, 3] - pose[:, :3, 3]).max()
        da = _angle(ours[name][:, :3, :3], pose[:, :3, :3]).max()
        assert dp < TOL_M, (name, dp)
        assert da < TOL_RAD, (name, da)


def test_puma_link_poses_match_pinocchio():
    kin = Kinematics.from_file(urdf_file())
    assert kin.moving == ('joint_1', 'joint_2', 'joint_3')
    assert [j.name for j in kin.fixed] == ['joint_4', 'joint_5', 'joint_6']
    lo, hi = np.array(POSITION_LIMITS).T
    q = np.random.default_rng(SEED).uniform(lo, hi, size=(N, 3))
    model = pinocchio.buildModelFromUrdf(str(urdf_file()))
    links = ['base_link'] + [f'link_{k}' for k in range(1, 7)]
    theirs = _pin_placements(model, q, links)
    ours = kin.link_poses({f'joint_{k + 1}': q[:, k] for k in range(3)})
    _compare(ours, theirs)


def test_oblique_tree_matches_pinocchio():
    kin = Kinematics.from_urdf(OBLIQUE)
    model = pinocchio.buildModelFromXML(OBLIQUE)
    rng = np.random.default_rng(SEED + 1)
    theta1, s, theta4 = rng.uniform(-3, 3, N), rng.uniform(-1, 1, N), rng.uniform(-3, 3, N)
    rows = []
    for a, b, c in zip(theta1, s, theta4):
        # Pinocchio's configuration: a continuous joint is (cos, sin); joints in its order
        q = np.zeros(model.nq)
        for name, val in (('j1', a), ('j2', b), ('j4', c)):
            jid = model.getJointId(name)
            iq = model.joints[jid].idx_q
            if model.joints[jid].nq == 2:
                q[iq:iq + 2] = np.cos(val), np.sin(val)
            else:
                q[iq] = val
        rows.append(q)
    theirs = _pin_placements(model, rows, ['root', 'a', 'b', 'c', 'd'])
    ours = kin.link_poses({'j1': theta1, 'j2': s, 'j4': theta4, 'unused': s})
    _compare(ours, theirs)


def test_joint_transforms_are_the_parent_to_child_poses():
    # /tf carries parent -> child: the relative pose of the two link frames
    kin = Kinematics.from_urdf(OBLIQUE)
    rng = np.random.default_rng(SEED + 2)
    pos = {'j1': rng.uniform(-3, 3, 20), 'j2': rng.uniform(-1, 1, 20),
           'j4': rng.uniform(-3, 3, 20)}
    poses = kin.link_poses(pos)
    for name, (xyz, quat) in kin.joint_transforms(pos).items():
        joint = next(j for j in kin.joints if j.name == name)
        rel = np.linalg.inv(poses[joint.parent]) @ poses[joint.child]
        assert np.allclose(rel[:, :3, 3], xyz, atol=1e-12)
        assert np.allclose(rel[:, :3, :3], quat_to_matrix(quat), atol=1e-12)
        assert np.allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-12)


def test_missing_joint_is_a_user_error_naming_it():
    kin = Kinematics.from_file(urdf_file())
    with pytest.raises(UserError, match='joint_3'):
        kin.joint_transforms({'joint_1': [0.0], 'joint_2': [0.0]})


@pytest.mark.parametrize('text, match', [
    ('<robot', 'not valid XML'),
    ('<sdf/>', 'root element'),
    ('<robot><joint name="f" type="floating"><parent link="a"/><child link="b"/></joint>'
     '</robot>', 'floating'),
    ('<robot><joint name="r" type="revolute"><parent link="a"/><child link="b"/>'
     '<axis xyz="0 0"/></joint></robot>', 'three finite numbers'),
])
def test_bad_urdf_is_a_one_line_user_error(text, match):
    with pytest.raises(UserError, match=match) as info:
        Kinematics.from_urdf(text)
    assert '\n' not in str(info.value)
