"""
The installed robot description ``urdf/puma560.urdf`` against the model.

It is up to date with its generator, carries the model's joints and limits, and is the same
rigid body as the closed-form dynamics when an independent library (Pinocchio) reads it.
"""

import importlib.util
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio
import pytest
import yaml

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.dynamics import Puma560
from puma_fuzzy_ctc.model.hardware import Hardware, hardware_preset, parse_hardware_params
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS, TORQUE_LIMITS, VELOCITY_LIMITS
from puma_fuzzy_ctc.model.params import PARAM_NAMES, load_parameter_set
from puma_fuzzy_ctc.model.urdf import urdf_file, urdf_text
from puma_fuzzy_ctc.resources import config_path
from puma_fuzzy_ctc.wire import DEFAULT_EFFORT_CONTROLLER, DEFAULT_JOINTS

ROOT = Path(__file__).resolve().parents[2]
URDF = ROOT / 'urdf' / 'puma560.urdf'
# Seeded random poses inside the joint limits (joint 1 does not enter A or G but is drawn
# too, so a wrong joint-1 axis would show).
SEED = 20260
N_POSES = 200


@pytest.fixture(scope='module')
def tree():
    return ET.parse(URDF).getroot()


@pytest.fixture(scope='module')
def pin_model():
    """Pinocchio's model of the URDF with the parameter set's motor inertias as armature."""
    model = pinocchio.buildModelFromUrdf(str(URDF))
    values = load_parameter_set().values
    model.armature = np.array([values[PARAM_NAMES.index(f'Im{k}')] for k in (1, 2, 3)])
    return model, model.createData()


@pytest.fixture(scope='module')
def poses():
    lo, hi = np.array(POSITION_LIMITS).T
    return np.random.default_rng(SEED).uniform(lo, hi, size=(N_POSES, 3))


def test_committed_file_is_what_the_generator_writes():
    assert URDF.read_text() == urdf_text(), 'run scripts/make_urdf.py and commit the file'


def test_urdf_file_resolves_to_the_committed_file():
    assert urdf_file().resolve() == URDF.resolve()


def test_actuated_joints_carry_the_model_limits(tree):
    joints = {j.get('name'): j for j in tree.findall('joint')}     # not ros2_control's
    for k, name in enumerate(DEFAULT_JOINTS):
        joint = joints[name]
        assert joint.get('type') == 'revolute'
        assert joint.find('axis').get('xyz') == '0 0 1'
        lim = joint.find('limit')
        got = [float(lim.get(key)) for key in ('lower', 'upper', 'velocity', 'effort')]
        assert got == [*POSITION_LIMITS[k], VELOCITY_LIMITS[k], TORQUE_LIMITS[k]]
    # the wrist is locked, as in the model
    assert [joints[f'joint_{k}'].get('type') for k in (4, 5, 6)] == ['fixed'] * 3
    assert sorted(joints) == [f'joint_{k}' for k in range(1, 7)]


def test_every_link_inertia_is_physical(tree):
    """Positive moments satisfying the triangle inequality (physics engines reject others)."""
    for link in tree.findall('link'):
        inertial = link.find('inertial')
        if inertial is None:
            continue
        i = inertial.find('inertia')
        ixx, iyy, izz = (float(i.get(k)) for k in ('ixx', 'iyy', 'izz'))
        assert min(ixx, iyy, izz) > 0, link.get('name')
        assert ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy, link.get('name')
        assert float(inertial.find('mass').get('value')) >= 0


def test_plant_config_stops_are_the_urdf_limits():
    """config/puma_fuzzy_ctc.yaml's plant stops are the model's limits, to the last bit."""
    data = yaml.safe_load(config_path('puma_fuzzy_ctc.yaml').read_text())
    (key,) = [k for k in data if k.split('/')[-1] == 'plant']     # plant or /**/plant
    params = data[key]['ros__parameters']
    lo, hi = np.array(POSITION_LIMITS).T
    assert params['position_lower_limits'] == list(lo)
    assert params['position_upper_limits'] == list(hi)


def test_pinocchio_gravity_matches_the_closed_form(pin_model, poses):
    """
    G(q) within 3 % of max |G| at every pose, sign included.

    The tolerance is relative to the largest component (joint 2's, 10-45 N m) because joint
    1 carries no gravity load and joint 3's passes through zero: a per-component relative
    error would blow up there. 3 % is the uncertainty of the fitted gravity constants
    (g1 = -37.2 +/- 0.5, g2 = -8.44 +/- 0.20 N m: 1.3-2.4 %); measured 0.2 %.
    """
    model, data = pin_model
    arm = Puma560()
    worst = 0.0
    for q in np.vstack([np.zeros(3), poses]):
        g_pin = pinocchio.computeGeneralizedGravity(model, data, q)
        g_cf = arm.gravity(q)
        err = np.abs(g_pin - g_cf).max() / np.abs(g_cf).max()
        worst = max(worst, err)
        assert err < 0.03, (q, g_pin, g_cf)
    print(f'\nG(q), Pinocchio vs closed form: max |dG| / max |G| = {worst:.4f} over '
          f'{N_POSES + 1} poses (seed {SEED})')


def _a11_gap(model, data, poses):
    """
    Compare Pinocchio's A(q) (with armature) with the closed form's over ``poses``.

    Return (worst |dA_ij| over the entries but a11, worst |da11|, the fit of the a11 gap on
    (1, cos^2 q2), the fit's largest residue).
    """
    arm = Puma560()
    worst_other, gap, rows = 0.0, [], []
    for q in poses:
        a_pin = pinocchio.crba(model, data, q)
        a_pin = np.triu(a_pin) + np.triu(a_pin, 1).T
        diff = np.abs(a_pin - arm.inertia(q))
        gap.append(a_pin[0, 0] - arm.inertia(q)[0, 0])
        rows.append([1.0, np.cos(q[1]) ** 2])
        diff[0, 0] = 0.0
        worst_other = max(worst_other, diff.max())
    coef, *_ = np.linalg.lstsq(np.array(rows), np.array(gap), rcond=None)
    residue = np.abs(np.array(rows) @ coef - np.array(gap)).max()
    return worst_other, np.abs(gap).max(), coef, residue


def test_pinocchio_inertia_matches_the_closed_form(pin_model, poses):
    """
    A(q) with motor armature: every entry within 0.01 kg m^2, all but a11 within 0.005.

    Armstrong's constants are printed to three significant figures (I6 = 0.333, I15 =
    0.00125, ...), so rounding alone allows a few 1e-4 kg m^2 per entry. a11 keeps a
    constant 0.006-0.008 kg m^2: the two moments fitted to it (docs/urdf.md) would need link
    1's Izz at -0.005 to cancel it, and a moment must stay positive; no cos^2(q2) part is
    left (under 0.005, the three-figure rounding).
    """
    worst_other, worst11, coef, residue = _a11_gap(*pin_model, poses)
    assert worst_other < 0.005 and worst11 < 0.01, (worst_other, worst11)
    assert abs(coef[1]) < 0.005 and residue < 0.005, (coef, residue)
    print(f'\nA(q), Pinocchio + armature vs closed form over {N_POSES} poses (seed {SEED}): '
          f'max |dA_ij| (ij != 11) {worst_other:.5f} kg m^2, max |da11| {worst11:.5f} '
          f'(= {coef[0]:.4f} + {coef[1]:.4f} C2^2, residue {residue:.5f})')


def test_the_link_tables_moments_give_armstrongs_a11_gap(poses):
    """
    With the link table's two moments, a11 is 0.12 + 0.22 cos^2(q2) kg m^2 heavier.

    Independent reason: Armstrong et al.'s fitted I1 and I3 disagree with their own link
    table (docs/urdf.md: the cos^2 part is close to the wrist's (m4 + m5 + m6) a2^2 =
    0.233 kg m^2, which their I3 leaves out). Only a11 changes; the shipped file's two
    fitted moments remove that gap and nothing else.
    """
    model = pinocchio.buildModelFromXML(urdf_text(measured=True))
    values = load_parameter_set().values
    model.armature = np.array([values[PARAM_NAMES.index(f'Im{k}')] for k in (1, 2, 3)])
    worst_other, worst11, coef, residue = _a11_gap(model, model.createData(), poses)
    assert worst_other < 0.005 and residue < 0.005, (worst_other, residue)
    assert 0.10 < coef[0] < 0.15 and 0.20 < coef[1] < 0.25, coef
    print(f'\nmeasured moments: a11 gap = {coef[0]:.4f} + {coef[1]:.4f} C2^2 kg m^2 '
          f'(residue {residue:.5f}), at most {worst11:.4f}')


def test_ros2_control_block_declares_bounded_effort_commands_and_three_states(tree):
    """Effort commands with min/max = -/+ the model's torque limits; an effort state too."""
    (block,) = tree.findall('ros2_control')
    assert block.get('type') == 'system'
    assert block.find('hardware/plugin').text == 'mock_components/GenericSystem'
    joints = block.findall('joint')
    assert [j.get('name') for j in joints] == list(DEFAULT_JOINTS)
    urdf_limits = {j.get('name'): float(j.find('limit').get('effort'))
                   for j in tree.findall('joint') if j.find('limit') is not None}
    for k, joint in enumerate(joints):
        (command,) = joint.findall('command_interface')
        assert command.get('name') == 'effort'
        params = {p.get('name'): float(p.text) for p in command.findall('param')}
        assert params == {'min': -TORQUE_LIMITS[k], 'max': TORQUE_LIMITS[k]}
        assert params['max'] == urdf_limits[joint.get('name')]      # one table, two places
        states = [s.get('name') for s in joint.findall('state_interface')]
        # effort: without it joint_state_broadcaster publishes NaN effort
        assert states == ['position', 'velocity', 'effort']


def test_hardware_plugin_is_a_parameter_of_the_generator():
    root = ET.fromstring(urdf_text(hardware_plugin='my_driver/MyArmSystem'))
    assert root.find('ros2_control/hardware/plugin').text == 'my_driver/MyArmSystem'


def _hardware_params(root):
    return {p.get('name'): p.text for p in root.findall('ros2_control/hardware/param')}


def test_topic_based_preset_names_its_plugin_and_topics():
    hw = hardware_preset('topic_based', {'joint_states_topic': '/arm1/states'})
    root = ET.fromstring(urdf_text(hardware=hw))
    assert root.find('ros2_control/hardware/plugin').text == \
        'topic_based_ros2_control/TopicBasedSystem'
    assert _hardware_params(root) == {'joint_commands_topic': '/puma560/joint_commands',
                                      'joint_states_topic': '/arm1/states'}
    assert root.find('gazebo') is None


def test_gazebo_preset_loads_gz_ros2_control_with_the_controllers_yaml():
    hw = hardware_preset('gazebo', gazebo_parameters='/opt/share/ros2_controllers.yaml')
    root = ET.fromstring(urdf_text(hardware=hw))
    assert root.find('ros2_control/hardware/plugin').text == 'gz_ros2_control/GazeboSimSystem'
    (plugin,) = root.findall('gazebo/plugin')
    assert plugin.get('filename') == 'gz_ros2_control-system'
    assert plugin.get('name') == 'gz_ros2_control::GazeboSimROS2ControlPlugin'
    assert plugin.find('parameters').text == '/opt/share/ros2_controllers.yaml'
    with pytest.raises(UserError, match='absolute path'):
        hardware_preset('gazebo')           # gz would not find a relative YAML


def test_a_drivers_plugin_gets_its_parameters():
    hw = hardware_preset('acme_driver/Puma560System', parse_hardware_params(
        ['robot_ip=192.168.0.2', 'port = 50001']))
    root = ET.fromstring(urdf_text(hardware=hw))
    assert root.find('ros2_control/hardware/plugin').text == 'acme_driver/Puma560System'
    assert _hardware_params(root) == {'robot_ip': '192.168.0.2', 'port': '50001'}


@pytest.mark.parametrize('items, match', [(['robot_ip'], 'NAME=VALUE'), (['=1'], 'NAME=VALUE'),
                                          (['a=1', 'a=2'], 'twice')])
def test_bad_hardware_parameters_are_one_line_errors(items, match):
    with pytest.raises(UserError, match=match):
        parse_hardware_params(items)


@pytest.mark.parametrize('plugin, params', [('NoSlash', {}), ('a/<b>', {}),
                                            ('a/B', {'x': 'say "hi"'})])
def test_names_that_would_break_the_xml_or_pluginlib_are_refused(plugin, params):
    with pytest.raises(UserError):
        Hardware(plugin, params)


def _make_urdf():
    spec = importlib.util.spec_from_file_location('make_urdf', ROOT / 'scripts' / 'make_urdf.py')
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_generator_command_line_writes_another_hardware_and_keeps_the_committed_file(
        tmp_path, capsys):
    out = tmp_path / 'puma560_topic.urdf'
    script = _make_urdf()
    assert script.main(['--hardware', 'topic_based', '--param',
                        'joint_states_topic=/arm1/states', '--out', str(out)]) == 0
    root = ET.parse(out).getroot()
    assert _hardware_params(root)['joint_states_topic'] == '/arm1/states'
    assert script.main(['--hardware', 'topic_based', '--param',
                        'joint_states_topic=/arm1/states', '--out', str(out), '--check']) == 0
    # without --out a non-mock hardware must not overwrite the committed mock description
    capsys.readouterr()
    assert script.main(['--hardware', 'topic_based']) == 1
    err = capsys.readouterr().err
    assert err.startswith('error: ') and err.count('\n') == 1 and '--out' in err
    assert URDF.read_text() == urdf_text()
    assert script.main(['--check']) == 0


def test_controllers_yaml_runs_the_effort_controller_on_the_urdf_joints():
    data = yaml.safe_load(config_path('ros2_controllers.yaml').read_text())
    cm = data['controller_manager']['ros__parameters']
    assert cm['update_rate'] == 1000
    assert cm['joint_state_broadcaster']['type'] == 'joint_state_broadcaster/JointStateBroadcaster'
    assert cm[DEFAULT_EFFORT_CONTROLLER]['type'] == 'effort_controllers/JointGroupEffortController'
    assert data[DEFAULT_EFFORT_CONTROLLER]['ros__parameters']['joints'] == list(DEFAULT_JOINTS)
    assert data['joint_state_broadcaster']['ros__parameters']['joints'] == list(DEFAULT_JOINTS)


def test_controllers_yaml_enforces_the_urdf_limits_and_broadcasts_every_state(tree):
    """
    The manager clamps commands to the URDF's limits; the broadcaster publishes effort.

    Jazzy's controller manager defaults ``enforce_command_limits`` to false (the URDF's
    min/max are then ignored). The broadcaster's ``interfaces`` must be the state
    interfaces the URDF declares, effort included, or joint_states carries no (or NaN)
    effort.
    """
    data = yaml.safe_load(config_path('ros2_controllers.yaml').read_text())
    assert data['controller_manager']['ros__parameters']['enforce_command_limits'] is True
    (block,) = tree.findall('ros2_control')
    for joint in block.findall('joint'):
        declared = [s.get('name') for s in joint.findall('state_interface')]
        assert data['joint_state_broadcaster']['ros__parameters']['interfaces'] == declared
    assert 'effort' in data['joint_state_broadcaster']['ros__parameters']['interfaces']


def test_link_1_mass_is_positive_on_the_waist_axis_and_changes_neither_a_nor_g(tree, poses):
    """
    Link 1's mass (there for physics engines) leaves A(q) and G(q) where they were.

    Oracle: Pinocchio on the shipped URDF against Pinocchio on the same text with link 1's
    mass set back to 0. A mass at a point of the (vertical) waist axis has no lever arm for
    gravity and no distance from the only axis that moves it, so both must agree to
    rounding (1e-12).
    """
    link1 = [link for link in tree.findall('link') if link.get('name') == 'link_1'][0]
    inertial = link1.find('inertial')
    assert float(inertial.find('mass').get('value')) > 0
    assert inertial.find('origin').get('xyz') == '0 0 0'    # frame 1's origin: on joint 1
    massless = ET.fromstring(urdf_text())
    for link in massless.findall('link'):
        if link.get('name') == 'link_1':
            link.find('inertial/mass').set('value', '0')
    models = [pinocchio.buildModelFromXML(text) for text in
              (URDF.read_text(), ET.tostring(massless, encoding='unicode'))]
    datas = [m.createData() for m in models]
    for q in poses[:50]:
        g = [pinocchio.computeGeneralizedGravity(m, d, q) for m, d in zip(models, datas)]
        a = [pinocchio.crba(m, d, q) for m, d in zip(models, datas)]
        np.testing.assert_allclose(g[0], g[1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.triu(a[0]), np.triu(a[1]), rtol=0, atol=1e-12)
