"""
The MuJoCo engine against the closed form: what agrees, what differs, and why.

Oracles: the closed-form model (`Puma560`, the drive's RK4) is an independent derivation
of the same arm (Armstrong's fitted constants, not the URDF); hand derivations for the
payload and the link scale. MuJoCo reads the URDF. Its two moments that enter only the
waist inertia a11 are fitted to the closed form's (docs/urdf.md); the link table's own
moments (``urdf_text(measured=True)``) give an a11 up to 0.35 kg m^2 heavier, as Pinocchio
shows too: the tests below show that this, and nothing else, is what the link parameters
change.
"""

import sys

import numpy as np
import pytest

from puma_fuzzy_ctc.control.reference import load_scenario
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.dynamics import Puma560
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS
from puma_fuzzy_ctc.model.params import PARAM_NAMES, as_param_array
from puma_fuzzy_ctc.model.urdf import urdf_text
from puma_fuzzy_ctc.simulation import Drive, Plant, simulate

pytest.importorskip('mujoco')
from puma_fuzzy_ctc.simulation.mujoco_engine import MujocoEngine  # noqa: E402

SEED = 20260
MODES = ('pd', 'flc', 'lyapunov')


@pytest.fixture(scope='module')
def engine():
    return MujocoEngine()


@pytest.fixture(scope='module')
def measured_engine(tmp_path_factory):
    """Return MuJoCo on the URDF with the link table's measured moments (heavier a11)."""
    path = tmp_path_factory.mktemp('urdf') / 'puma560_measured.urdf'
    path.write_text(urdf_text(measured=True))
    return MujocoEngine(urdf=path)


@pytest.fixture(scope='module')
def poses():
    lo, hi = np.array(POSITION_LIMITS).T
    return np.random.default_rng(SEED).uniform(lo, hi, size=(50, 3))


@pytest.fixture(scope='module')
def urdf_plant(measured_engine):
    """
    Armstrong's constants with I1 and I3 replaced by what the measured moments' a11 says.

    a11 = I1 + I3 cos^2(q2) + (terms in q3 that agree, see test_mass_matrix...): the gap
    MuJoCo - A on (1, cos^2 q2) at two poses gives the two constants' gaps exactly.
    """
    p = as_param_array(None)
    arm = Puma560()
    gaps = [measured_engine.mass_matrix(q, p)[0, 0] - arm.inertia(q)[0, 0]
            for q in (np.array([0.0, 0.0, 0.3]), np.array([0.0, np.pi / 2, 0.3]))]
    out = p.copy()
    out[PARAM_NAMES.index('I1')] += gaps[1]            # cos^2(pi/2) = 0
    out[PARAM_NAMES.index('I3')] += gaps[0] - gaps[1]
    return out


def test_gravity_agrees_with_the_closed_form_within_0_05_n_m(engine, poses):
    """
    50 seeded poses; 0.05 N m is issue 21's bound (measured 0.048).

    The remainder is the closed form's fitted, three-figure gravity constants against the
    URDF's link masses (g1 = -37.2 +/- 0.5 N m alone allows ten times more).
    """
    arm = Puma560()
    worst = max(np.abs(engine.gravity(q) - arm.gravity(q)).max() for q in poses)
    assert worst < 0.05


def _a11_fit(engine, poses, p):
    """Fit MuJoCo's a11 - A's on (1, cos^2 q2); return (coef, residue, worst other entry)."""
    arm = Puma560()
    rows, gap, other = [], [], 0.0
    for q in poses:
        diff = engine.mass_matrix(q, p) - arm.inertia(q)
        gap.append(diff[0, 0])
        rows.append([1.0, np.cos(q[1]) ** 2])
        diff[0, 0] = 0.0
        other = max(other, np.abs(diff).max())
    coef, *_ = np.linalg.lstsq(np.array(rows), np.array(gap), rcond=None)
    return coef, np.abs(np.array(rows) @ coef - np.array(gap)).max(), other


def test_mass_matrix_is_a_and_armature_is_the_motor_inertia(engine, measured_engine, poses):
    """
    The MuJoCo mass matrix is A(q) with the motor inertias as armature.

    Shipped URDF: every entry but a11 within 0.005 kg m^2 (Armstrong's three significant
    figures), a11 within 0.01 with no cos^2(q2) part (the constant 0.007 left needs a
    negative moment, docs/urdf.md). The link table's moments: the same entries, a11 heavier
    by a constant plus a cos^2(q2) term (I1 and I3 only). Without armature the diagonal
    drops by exactly Im1..Im3.
    """
    p = as_param_array(None)
    no_armature = p.copy()
    im = [PARAM_NAMES.index(f'Im{k}') for k in (1, 2, 3)]
    no_armature[im] = 0.0
    arm = Puma560()
    for q in poses[:20]:
        assert np.abs(engine.mass_matrix(q, p) - arm.inertia(q)).max() < 0.01
        np.testing.assert_allclose(np.diag(engine.mass_matrix(q, p)
                                           - engine.mass_matrix(q, no_armature)), p[im],
                                   rtol=0, atol=1e-12)
    coef, residue, other = _a11_fit(engine, poses[:20], p)
    assert other < 0.005 and residue < 0.005 and abs(coef[1]) < 0.005, (coef, other)
    coef, residue, other = _a11_fit(measured_engine, poses[:20], p)
    assert other < 0.005 and residue < 0.005, (coef, other)
    assert 0.05 < coef[0] < 0.2 and 0.1 < coef[1] < 0.3     # docs/urdf.md: 0.12, 0.22


@pytest.mark.parametrize('scenario', ['step', 'ramp'])
def test_closed_loop_trajectories_agree_and_the_waist_gap_is_a11(engine, measured_engine,
                                                                 urdf_plant, scenario):
    """
    Step and ramp trajectories agree; what the link table's moments add is a11.

    5 s, every mode, frictionless, no payload: every joint within 1e-2 rad of the
    closed-form plant (issue 21; measured 6.6e-4). With the link table's measured moments
    the pd step's waist is off by more than 1e-2 (measured 2.3e-2), and the closed-form
    plant given that file's a11 (I1, I3 from its mass matrix) brings every joint back
    within 1e-3 (measured 1e-4): the link parameters explain the difference.
    """
    scn = load_scenario(scenario)
    for mode in MODES:
        mj = simulate(scn, mode, engine=engine)
        cf = simulate(scn, mode)
        assert np.abs(mj.q - cf.q).max() < 1e-2, (mode, np.abs(mj.q - cf.q).max(axis=0))
        mj_m = simulate(scn, mode, engine=measured_engine)
        if scenario == 'step' and mode == 'pd':
            assert np.abs(mj_m.q - cf.q).max(axis=0)[0] > 1e-2
        cf_u = simulate(scn, mode, plant=urdf_plant)
        assert np.abs(mj_m.q - cf_u.q).max() < 1e-3, mode
        assert mj.settings['engine']['name'] == 'mujoco'
        assert cf.settings['engine']['name'] == 'closed_form'
        assert mj.settings['engine']['urdf_sha256'] != mj_m.settings['engine']['urdf_sha256']


def test_without_armature_the_plants_part():
    """The motor inertias matter: drop them from MuJoCo alone and a pd step differs > 0.05."""
    p = as_param_array(None)
    scn = load_scenario('step')
    cf = simulate(scn, 'pd', plant=p)
    p[[PARAM_NAMES.index(f'Im{k}') for k in (1, 2, 3)]] = 0.0
    # the closed-form plant keeps its Im (A includes them); MuJoCo gets none
    mj = MujocoEngine()
    q_mj = simulate(scn, 'pd', engine=mj, plant=p).q
    assert np.abs(q_mj - cf.q).max() > 0.05


def test_free_motion_under_a_constant_torque_agrees(engine, measured_engine, urdf_plant):
    """
    Free motion under a constant torque agrees.

    1 s open loop from rest, no stops or clamp, joint 3 swinging 3 rad: every joint within
    1e-2 rad (what is left, about 2e-3 rad on joints 2-3, is the 0.05 N m of gravity and the
    three-figure inertias integrated open loop). With the link table's moments the waist is
    off 10 times more than that, and the closed form given their a11 brings it back below
    the shipped file's gap (measured 0.041 -> 1e-4 rad).
    """
    tau = np.array([5.0, -20.0, 5.0])
    q0 = (0.0, -1.0, 1.0)
    gaps = []
    for mj, p in ((engine, as_param_array(None)), (measured_engine, as_param_array(None)),
                  (measured_engine, urdf_plant)):
        q_mj, _ = mj.free_motion(tau, 1000, q0=q0, p=p, drive=Drive.unlimited())
        arm = Plant(p, q0=q0, drive=Drive.unlimited())
        q_cf = np.array([arm.q.copy()] + [arm.step(tau)[0].copy() for _ in range(1000)])
        assert np.ptp(q_cf[:, 2]) > 2.0             # a large motion, not a twitch
        gaps.append(np.abs(q_mj - q_cf).max(axis=0))
    assert gaps[0].max() < 1e-2, gaps
    assert gaps[1][0] > 10 * gaps[0][0] and gaps[2][0] < gaps[0][0], gaps


def test_viscous_friction_is_the_same_on_both_engines(measured_engine, urdf_plant):
    """Joint damping (MuJoCo) and friction in the RK4 derivative (closed form) agree."""
    drive = Drive.unlimited(viscous=(5.8, 9.5, 4.0))
    tau = np.array([20.0, -30.0, 10.0])
    engine = measured_engine        # with the a11 matched exactly, rounding aside
    q_mj, qd_mj = engine.free_motion(tau, 500, p=urdf_plant, drive=drive)
    arm = Plant(urdf_plant, drive=drive)
    states = [arm.step(tau) for _ in range(500)]
    assert np.abs(q_mj[-1] - states[-1][0]).max() < 1e-3
    free, _ = engine.free_motion(tau, 500, p=urdf_plant, drive=Drive.unlimited())
    assert np.abs(free[-1] - q_mj[-1]).max() > 1e-2     # and the friction did something


def test_a_payload_adds_its_weight_at_the_wrist_centre():
    """
    A payload adds its weight at the wrist centre (hand derivation).

    At q = 0 the wrist centre is a2 + a3 = 0.4318 - 0.0203 m from joint 2's axis
    horizontally and on joint 3's lever a3 = -0.0203 m: 2.5 kg adds m g times those.
    """
    q = np.zeros(3)
    base = MujocoEngine().gravity(q)
    loaded = MujocoEngine(payload=2.5).gravity(q)
    dg = loaded - base
    mg = 2.5 * 9.81
    np.testing.assert_allclose(np.abs(dg), [0.0, mg * 0.4115, mg * 0.0203], atol=1e-9)


def test_link_scale_scales_gravity():
    """Gravity is linear in the link masses (centres of mass unchanged)."""
    q = np.array([0.3, -0.7, 1.1])
    np.testing.assert_allclose(MujocoEngine(link_scale=1.3).gravity(q),
                               1.3 * MujocoEngine().gravity(q), rtol=1e-12)


def test_a_urdf_that_does_not_compile_is_one_line_of_error(tmp_path):
    bad = tmp_path / 'bad.urdf'
    bad.write_text('<robot name="x"><link name="a"/><joint name="j" type="revolute">'
                   '<parent link="a"/><child link="b"/></joint></robot>')
    with pytest.raises(UserError, match=r'^MuJoCo cannot compile the URDF .*bad\.urdf: ') as e:
        MujocoEngine(urdf=bad)
    assert '\n' not in str(e.value)


def test_missing_mujoco_names_the_fix(monkeypatch):
    monkeypatch.setitem(sys.modules, 'mujoco', None)
    with pytest.raises(UserError, match=r'pip install mujoco'):
        MujocoEngine()


def test_core_imports_without_mujoco():
    import subprocess
    code = ('import sys; sys.modules["mujoco"] = None; import puma_fuzzy_ctc.simulation, '
            'puma_fuzzy_ctc.evaluation.robustness; print("ok")')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.stdout.strip() == 'ok', out.stderr


def test_the_plant_stepper_with_mujoco_is_the_offline_run(engine):
    """`Plant(engine=...)` (the plant node's core) steps exactly as `simulate` does."""
    from puma_fuzzy_ctc.control import ComputedTorqueController
    scn = load_scenario('step', duration=0.3)
    offline = simulate(scn, 'pd', engine=engine)
    ctrl = ComputedTorqueController('pd')
    arm = Plant(q0=scn.q0, engine=engine)
    for k in range(len(offline.t) - 1):
        tau = ctrl.compute(arm.q.copy(), arm.qd.copy(), offline.q_ref[k], offline.qd_ref[k],
                           offline.qdd_ref[k])
        arm.step(tau)
        np.testing.assert_array_equal(arm.q, offline.q[k + 1])


def test_a_plant_node_engine_name_is_checked():
    with pytest.raises(UserError, match=r"engine must be one of \('closed_form', 'mujoco'\)"):
        Plant(engine='gazebo')


def test_rollout_is_free_motion_without_a_drive(engine):
    """The rollout module of MuJoCo (the bench's batch) steps exactly as `free_motion`."""
    tau = np.array([[5.0, -20.0, 5.0], [-3.0, 10.0, 0.0]])
    q0 = np.array([[0.0, -1.0, 1.0], [0.2, 0.0, 0.5]])
    q_r = engine.rollout(q0, tau, 200, threads=2)
    for b in range(2):
        q_f, _ = engine.free_motion(tau[b], 200, q0=q0[b], drive=Drive.unlimited())
        np.testing.assert_array_equal(q_r[b], q_f[1:])


def test_warm_up_leaves_the_mujoco_plant_as_it_was(engine):
    """The plant node warms MuJoCo's first tick at configure; nothing a later tick sees moves."""
    def run(warm):
        plant = Plant(q0=(0.1, -0.2, 0.3), qd0=(0.5, 0.0, -0.2), engine=engine)
        if warm:
            plant.warm_up()
        out = []
        for k in range(13):
            q, qd = plant.hold() if 5 <= k < 8 else plant.step(np.array([5.0, -60.0 + k, 10.0]))
            out.append(np.concatenate([q, qd, plant.applied]))
        return np.array(out), plant.events, plant.steps
    cold, warm = run(False), run(True)
    np.testing.assert_array_equal(warm[0], cold[0])
    assert warm[1:] == cold[1:]


def test_a_diverging_mujoco_step_raises_and_keeps_the_state(engine):
    """
    The MuJoCo engine turns off its own reaction to a huge acceleration (a reset home).

    With it on, a torque of 1e12 N m put the arm back at q = 0 and the plant went on as if
    nothing had happened; the drive must report the divergence as the closed form does.
    """
    plant = Plant(q0=(0.3, 0.2, 0.1), drive=Drive.unlimited(), engine=engine)
    with pytest.raises(FloatingPointError, match=r'plant state diverged at t = 0\.000 s'):
        plant.step((1e12, 1e12, 1e12))
    np.testing.assert_array_equal(plant.q, [0.3, 0.2, 0.1])
    np.testing.assert_array_equal(plant.qd, [0.0, 0.0, 0.0])
    assert plant.steps == 0


def test_the_compiled_tick_is_the_bindings_tick_to_the_bit(engine):
    """
    The plant's compiled tick (ctypes ``mj_step`` in numba) against one written with the bindings.

    The reference sets MuJoCo's state and torque through the bindings' arrays, subtracts the
    closed-form drive's Coulomb torque, calls ``mujoco.mj_step`` and applies the drive's
    stops: the same tick, none of the compiled path's code but the drive's. With friction,
    commands that hit the clamp and a stop, and a hold.
    """
    import mujoco
    from puma_fuzzy_ctc.simulation.drive import apply_stops, coulomb_torque, drive_torque
    drive = Drive(viscous=(5.8, 9.5, 4.0), coulomb_pos=(24.7, 13.6, 7.1),
                  coulomb_neg=(27.2, 7.7, 5.6))
    d = drive.as_array()
    plant = Plant(q0=(0.1, -0.2, 3.8), qd0=(0.5, 0.0, 2.0), drive=drive, engine=engine)
    p = plant.params
    model = engine.model(p, drive)
    data = mujoco.MjData(model)
    x = np.full(9, np.nan)
    x[0:6] = [0.1, -0.2, 3.8, 0.5, 0.0, 2.0]
    x_new, applied = np.empty(9), np.empty(3)
    ev = np.zeros(len(plant.events), dtype=np.int64)
    for k in range(400):
        hold = 150 <= k < 180
        tau = np.array([5.0, -300.0 + 2.0 * k, 40.0 * np.sin(0.05 * k)])
        q, qd = plant.hold() if hold else plant.step(tau)
        drive_torque(x, tau, hold, p, d, applied, ev)
        data.qpos[:], data.qvel[:] = x[0:3], x[3:6]
        data.qfrc_applied[:] = applied
        for j in range(3):     # the Coulomb part: the viscous one is MuJoCo's damping
            data.qfrc_applied[j] -= coulomb_torque(x[3 + j], d, j)
        mujoco.mj_step(model, data)
        assert apply_stops(x, *data.qpos, *data.qvel, d, x_new, ev)
        x[:] = x_new
        np.testing.assert_array_equal(q, x[0:3], err_msg=f'tick {k}')
        np.testing.assert_array_equal(qd, x[3:6], err_msg=f'tick {k}')
        np.testing.assert_array_equal(plant.applied, applied)
    assert plant.events == dict(zip(plant.events, ev.tolist()))
    assert plant.events['clamped'] > 0 and plant.events['stop_hits'] > 0
    assert plant.events['holds'] == 30


def test_a_mujoco_package_without_its_library_is_one_line_of_error(monkeypatch, tmp_path):
    import mujoco
    from puma_fuzzy_ctc.simulation.mujoco_kernel import mj_step_function
    assert mj_step_function().restype is None        # the shipped wheel has it
    monkeypatch.setattr(mujoco, '__file__', str(tmp_path / '__init__.py'))
    with pytest.raises(UserError, match=r'libmujoco\.so.*pip install --force-reinstall mujoco'):
        mj_step_function()
