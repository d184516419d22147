"""
Tests of the drive (puma_fuzzy_ctc.simulation.drive): clamp, stops, safe reaction, Plant.

Oracles: the hold law's formula evaluated here from the model's own gravity torque; the
torque limits and stops as numbers; the issue's acceptance bars for the safe reaction
(issue 13: a controller lost 0.12 s into the step, every joint within 0.3 rad of where it
was, |q'| < 0.01 rad/s, no stop contact), with the plain gravity hold of before as the
positive control (it fails those bars); the integrator at 16 RK4 steps per tick as the
reference for the substeps measurement.
"""

import numpy as np
from numpy.testing import assert_allclose, assert_array_equal
import pytest

from puma_fuzzy_ctc.control.laws import ComputedTorqueController, MODES
from puma_fuzzy_ctc.control.reference import load_scenario
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.model import dynamics as dyn
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS, TORQUE_LIMITS
from puma_fuzzy_ctc.model.params import as_param_array, load_parameter_set
from puma_fuzzy_ctc.simulation.drive import (DEFAULT_SUBSTEPS, HOLD_KD, HOLD_KP, Drive,
                                             Plant)
from puma_fuzzy_ctc.simulation.simulate import simulate

LO, HI = np.array(POSITION_LIMITS).T
P = as_param_array(None)
KILL_S = 0.12            # controller lost this long into the step (issue 13's case)
TIMEOUT_S = 0.02         # the plant's command_timeout: the last command is applied so long
HOLD_S = 2.5             # observed afterwards, as in the issue
SETTLE_S = 1.0           # |q'| < 0.01 rad/s from here on


def _lost_controller(mode='lyapunov', drive=None, params=None, substeps=DEFAULT_SUBSTEPS,
                     kill_s=KILL_S):
    """
    Run the step under ``mode``, lose the controller, hold.

    KILL_S of the step, the last command for TIMEOUT_S, then the safe reaction for HOLD_S.
    Returns (q at the fault, qd at the fault, q, qd, plant).
    """
    sc = load_scenario('step')
    ctrl = ComputedTorqueController(mode)
    plant = Plant(params, q0=sc.q0, substeps=substeps, drive=drive)
    tau = None
    for k in range(int(round(kill_s / plant.dt))):
        tau = ctrl.compute(plant.q, plant.qd, *sc.reference.sample(k * plant.dt))
        plant.step(tau)
    q_fault, qd_fault = plant.q.copy(), plant.qd.copy()
    for _ in range(int(round(TIMEOUT_S / plant.dt))):
        plant.step(tau)
    q, qd = [], []
    for _ in range(int(round(HOLD_S / plant.dt))):
        plant.hold()
        q.append(plant.q.copy())
        qd.append(plant.qd.copy())
    return q_fault, qd_fault, np.array(q), np.array(qd), plant


# --- the safe reaction on a moving arm (issue 13 item 1) --------------------------------

@pytest.mark.parametrize('mode, kill_s, bound', [('lyapunov', 0.12, 0.3),
                                                 ('lyapunov', 0.18, 0.3),
                                                 ('flc', 0.12, 0.5), ('pd', 0.12, 0.5)])
def test_safe_reaction_brakes_and_holds_a_moving_arm(mode, kill_s, bound):
    """
    Stop within the bound, settle, touch no stop.

    Mode lyapunov (the params file's) is the issue's case, bar 0.3 rad: killed at 0.12 s
    (1.6 rad/s with today's gains) and at 0.18 s (1.87 rad/s, the issue's speed). pd and
    flc move faster at 0.12 s (2.7-3.2 rad/s) and braking is
    torque-limited: joint 1 decelerates at most at about 97.6 / 3.9 = 25 rad/s^2, so 2.9
    rad/s needs >= 0.17 rad to stop plus ~0.06 rad during command_timeout; bound 0.5.
    """
    q_fault, qd_fault, q, qd, plant = _lost_controller(mode, kill_s=kill_s)
    assert np.all(np.abs(qd_fault) > 1.5), qd_fault
    drift = np.abs(q - q_fault).max(axis=0)
    settled = np.abs(qd[int(SETTLE_S / plant.dt):]).max(axis=0)
    print(f'\n{mode}: speed at the fault {np.abs(qd_fault).round(3).tolist()} rad/s; drift '
          f'{drift.round(4).tolist()} rad; speed max after {SETTLE_S} s of hold '
          f'{settled.tolist()} rad/s; events {plant.events}')
    assert np.all(drift <= bound), drift
    assert np.all(settled < 0.01), settled
    assert plant.events['stop_hits'] == 0
    assert np.all(q > LO) and np.all(q < HI)
    assert plant.holding


def test_gravity_hold_alone_fails_the_bars():
    # Positive control: the previous safe reaction (G(q) only: hold gains 0) on the same
    # arm drifts far beyond 0.3 rad or reaches a stop, so the test above measures the law.
    q_fault, _, q, qd, plant = _lost_controller(drive=Drive(hold_kp=0.0, hold_kd=0.0))
    drift = np.abs(q - q_fault).max(axis=0)
    print(f'\ngravity hold only: drift {drift.round(3).tolist()} rad, speed at the end '
          f'{np.abs(qd[-1]).round(3).tolist()} rad/s, events {plant.events}')
    assert drift.max() > 1.0 or plant.events['stop_hits'] > 0, drift


def test_safe_reaction_holds_a_perturbed_plant():
    # The hold uses the plant's own G; on an uncertain draw the bars hold too.
    draw = load_parameter_set('armstrong1986').sample(seed=5)
    q_fault, _, q, qd, plant = _lost_controller(params=draw)
    assert np.all(np.abs(q - q_fault).max(axis=0) <= 0.3)
    assert np.all(np.abs(qd[int(SETTLE_S / plant.dt):]) < 0.01)
    assert plant.events['stop_hits'] == 0


def test_hold_law_torque_is_gravity_plus_pd_about_the_latched_pose():
    q0, qd0 = np.array([0.3, -0.7, 1.1]), np.array([0.5, -1.0, 1.5])
    plant = Plant(q0=q0, qd0=qd0, drive=Drive.unlimited())
    plant.hold()
    # first tick: latched at q0, so only gravity and damping
    g = np.array(dyn.gravity_terms(*q0, P))
    assert_allclose(plant.applied, g - np.array(HOLD_KD) * qd0, rtol=1e-14, atol=1e-12)
    assert_array_equal(plant.hold_pose, q0)
    q1, qd1 = plant.q.copy(), plant.qd.copy()
    plant.hold()
    expected = (np.array(dyn.gravity_terms(*q1, P)) + np.array(HOLD_KP) * (q0 - q1)
                - np.array(HOLD_KD) * qd1)
    assert_allclose(plant.applied, expected, rtol=1e-14, atol=1e-12)
    assert plant.events['holds'] == 2


def test_hold_at_rest_is_pure_gravity_compensation():
    q0 = (0.2, -0.4, 0.6)
    plant = Plant(q0=q0)
    for _ in range(1000):
        plant.hold()
    # G(q) exactly balances gravity: the arm does not move, the PD part stays ~0
    assert_allclose(plant.q, q0, rtol=0, atol=1e-12)
    assert_allclose(plant.applied, dyn.gravity_terms(*q0, P), rtol=0, atol=1e-9)


def test_hold_torque_is_clamped():
    # 5 rad/s on joint 2: Kd q' = 700 N m would exceed joint 2's 186.4 N m
    plant = Plant(q0=(0.0, -0.5, 0.5), qd0=(0.0, -5.0, 0.0))
    plant.hold()
    assert plant.applied[1] == pytest.approx(TORQUE_LIMITS[1])
    assert plant.events['clamped'] == 1


def test_a_command_releases_the_latch():
    plant = Plant(q0=(0.1, -0.2, 0.3), qd0=(1.0, 0.0, 0.0))
    plant.hold()
    assert plant.holding
    plant.step((0.0, 0.0, 0.0))
    assert not plant.holding and np.all(np.isnan(plant.hold_pose))
    q_onset = plant.q.copy()
    assert q_onset[0] > 0.1        # the arm moved on since the first latch
    plant.hold()                   # a new onset latches the new pose
    assert_array_equal(plant.hold_pose, q_onset)


# --- non-finite torques (issue 13 item 3, drive side) -----------------------------------

@pytest.mark.parametrize('bad', [(np.nan, 0.0, 0.0), (0.0, np.inf, 0.0), (0.0, 0.0, -np.inf)])
def test_nonfinite_command_is_never_integrated(bad):
    q0, qd0 = (0.2, -0.3, 0.4), (0.5, 0.5, 0.5)
    plant = Plant(q0=q0, qd0=qd0)
    plant.step(bad)
    assert np.all(np.isfinite(plant.q)) and np.all(np.isfinite(plant.qd))
    assert np.all(np.isfinite(plant.applied))
    # the safe reaction's torque instead, counted
    g = np.array(dyn.gravity_terms(*q0, P))
    assert_allclose(plant.applied, g - np.array(HOLD_KD) * np.array(qd0), rtol=1e-14)
    assert plant.events['nonfinite'] == 1 and plant.events['holds'] == 1
    assert plant.holding


# --- clamp and stops ---------------------------------------------------------------------

def test_torque_is_clamped_to_the_drive_limits():
    plant = Plant(q0=(0.0, -0.5, 0.5), drive=Drive(torque_limits=(10.0, 50.0, 5.0)))
    plant.step((1e4, -1e4, 3.0))
    assert_array_equal(plant.applied, (10.0, -50.0, 3.0))
    assert plant.events['clamped'] == 1
    plant.step((1.0, 2.0, 3.0))
    assert plant.events['clamped'] == 1


def test_joints_stop_hard_and_leave_the_stop_freely():
    plant = Plant(q0=(0.0, -0.5, 0.5))
    push = (TORQUE_LIMITS[0], -TORQUE_LIMITS[1], TORQUE_LIMITS[2])
    q = []
    for _ in range(2000):
        plant.step(push)
        q.append(plant.q.copy())
    q = np.array(q)
    assert np.all(q >= LO) and np.all(q <= HI)
    assert_array_equal(plant.q, (HI[0], LO[1], HI[2]))
    assert_array_equal(plant.qd, 0.0)
    assert plant.events['stop_hits'] > 0
    hits = plant.events['stop_hits']
    for _ in range(50):   # pushed back: the stop holds nothing back
        plant.step((-TORQUE_LIMITS[0], 0.0, 0.0))
    assert plant.q[0] < HI[0] and plant.qd[0] < 0
    assert plant.events['stop_hits'] > hits   # joints 2 and 3 still rest on theirs


def test_unlimited_drive_has_no_stops():
    plant = Plant(q0=(HI[0] - 1e-3, 0.0, 0.0), qd0=(2.0, 0.0, 0.0), drive=Drive.unlimited())
    for _ in range(10):
        plant.step(plant.gravity())
    assert plant.q[0] > HI[0] and plant.events['stop_hits'] == 0


def test_divergence_raises_and_keeps_the_state():
    plant = Plant(q0=(0.0, 0.0, 0.0), qd0=(0.0, 0.0, 999.0), drive=Drive.unlimited())
    q_before, qd_before = plant.q.copy(), plant.qd.copy()
    with pytest.raises(FloatingPointError, match=r'plant state diverged at t = 0\.000 s'):
        plant.step((0.0, 0.0, 1e9))
    assert_array_equal(plant.q, q_before)
    assert_array_equal(plant.qd, qd_before)
    assert plant.steps == 0


# --- settings ----------------------------------------------------------------------------

@pytest.mark.parametrize('kwargs, match', [
    ({'torque_limits': (1.0, -1.0, 1.0)}, r'drive torque_limits must be > 0'),
    ({'torque_limits': (1.0, 1.0)}, r'drive torque_limits must be 3 numbers'),
    ({'hold_kp': (1.0, -1.0, 1.0)}, r'drive hold_kp must be finite and >= 0'),
    ({'hold_kd': (np.inf, 1.0, 1.0)}, r'drive hold_kd must be finite and >= 0'),
    ({'position_lower': (0.0, 0.0, 0.0), 'position_upper': (1.0, 0.0, 1.0)},
     r'drive position_lower must be below position_upper'),
    ({'position_lower': (np.nan, 0.0, 0.0)}, r'drive position_lower must be 3 numbers'),
])
def test_bad_drive_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Drive(**kwargs)


def test_drive_record_layout():
    d = Drive()
    rec = d.as_array()
    assert rec.shape == (24,)
    assert_array_equal(rec[15:], np.zeros(9))      # no friction by default
    assert_array_equal(rec[:3], TORQUE_LIMITS)
    assert_array_equal(rec[3:6], LO)
    assert_array_equal(rec[6:9], HI)
    assert_array_equal(rec[9:12], HOLD_KP)
    assert_array_equal(rec[12:15], HOLD_KD)
    assert d.to_dict()['hold_kd'] == list(HOLD_KD)


@pytest.mark.parametrize('substeps', [0, 2.5])
def test_bad_substeps(substeps):
    with pytest.raises(ValueError, match=r'substeps must be a positive integer'):
        Plant(substeps=substeps)


# --- the substeps default (docs/drive.md) ------------------------------------------------

METRICS = ('iae', 'ise', 'itae', 'rms', 'peak')


def test_substeps_1_vs_4_metrics_of_the_default_scenarios():
    """One RK4 step per tick: every error metric within 1e-9 relative of four steps."""
    worst = 0.0
    for name in ('step', 'ramp'):
        sc = load_scenario(name)
        for mode in MODES:
            one, four = (simulate(sc, mode, substeps=s) for s in (1, 4))
            m1 = tracking_metrics(one.t, one.q, one.q_ref)
            m4 = tracking_metrics(four.t, four.q, four.q_ref)
            for key in METRICS:
                rel = np.abs(m1[key] - m4[key]) / np.abs(m4[key])
                worst = max(worst, float(rel.max()))
            assert int(one.events['stop_hits']) == int(four.events['stop_hits']) == 0
    print(f'\nsubsteps 1 vs 4, step and ramp, 3 modes: worst relative metric change '
          f'{worst:.1e}')
    assert worst < 1e-9


def test_substeps_do_not_change_a_hard_stop_contact():
    """
    Drive all three joints into their stops at full torque at 1, 4 and 16 substeps.

    The contact tick and the state at every tick are the same to 1e-8. The stops act at the
    end of a tick (as the held torque changes only there), so the substep count changes
    only the smooth flow between contacts.
    """
    push = (TORQUE_LIMITS[0], -TORQUE_LIMITS[1], TORQUE_LIMITS[2])
    runs = {}
    for sub in (1, 4, 16):
        plant = Plant(substeps=sub)
        x = []
        for _ in range(2000):
            plant.step(push)
            x.append(np.r_[plant.q, plant.qd])
        runs[sub] = np.array(x)
    contact = {sub: [int(np.argmax(np.isclose(x[:, j], stop, rtol=0, atol=0)))
                     for j, stop in enumerate((HI[0], LO[1], HI[2]))]
               for sub, x in runs.items()}
    dev = {sub: float(np.abs(runs[sub] - runs[16]).max()) for sub in (1, 4)}
    print(f'\nstop contact ticks {contact}; max |state - state(16 substeps)| {dev}')
    assert contact[1] == contact[4] == contact[16]
    assert min(contact[1]) > 0
    assert dev[1] < 1e-8 and dev[4] < 1e-8


def _ticks(plant):
    """Five commanded ticks, three safe-reaction ticks, five commanded: every output."""
    out = []
    for k in range(13):
        tau = np.array([5.0, -60.0 + k, 10.0])
        q, qd = plant.hold() if 5 <= k < 8 else plant.step(tau)
        out.append(np.concatenate([q, qd, plant.applied, [plant.holding]]))
    return np.array(out), plant.events, plant.steps


@pytest.mark.parametrize('drive', [Drive(), Drive(delay=2), Drive(viscous=(1.0, 2.0, 0.5))])
def test_warm_up_leaves_the_plant_as_it_was(drive):
    """The plant node's warm-up at configure changes nothing a later tick sees."""
    def plant():
        return Plant(q0=(0.1, -0.2, 0.3), qd0=(0.5, 0.0, -0.2), drive=drive)
    warm = plant()
    warm.warm_up()
    assert warm.steps == 0 and not any(warm.events.values())
    cold_out, warm_out = _ticks(plant()), _ticks(warm)
    assert_array_equal(warm_out[0], cold_out[0])
    assert warm_out[1:] == cold_out[1:]
