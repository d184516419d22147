"""
What a real arm adds, as options of the drive and of `simulate`: friction, delay, sensor.

Oracles: scipy's adaptive integrator on the closed-form dynamics with the friction written
out here (for the drive's friction inside its RK4); the controller's own `compute` fed the
state the sensor is documented to deliver (for noise and quantisation); the command of an
earlier tick (for the delay).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from puma_fuzzy_ctc.control import ComputedTorqueController, load_scenario
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.dynamics import Puma560
from puma_fuzzy_ctc.simulation import Drive, Plant, Sensor, simulate
from puma_fuzzy_ctc.simulation.drive import COULOMB_EPS
from puma_fuzzy_ctc.simulation.real_arm import load_real_arm

SCN = load_scenario('step', duration=0.3)
BIG = (1e9,) * 3     # no saturation: the torque is the law's own
FRICTION = dict(viscous=(5.8, 9.5, 4.0), coulomb_pos=(24.7, 13.6, 7.1),
                coulomb_neg=(27.2, 7.65, 5.64))


def test_everything_is_off_by_default():
    d = Drive()
    assert not d.has_friction and d.delay == 0
    assert not Sensor().noisy and Sensor().quantum_q == 0.0
    assert simulate(SCN, 'pd').settings['sensor'] == Sensor().to_dict()


def test_friction_inside_the_rk4_matches_an_adaptive_integrator():
    """
    0.5 s open loop under a constant torque, Coulomb and viscous friction on.

    scipy's DOP853 at rtol 1e-10 is the oracle. At 1 ms the RK4 is off by 2.4e-6 rad
    (measured; the Coulomb zone near q' = 0 is stiff, slope Tc / 0.01 rad/s) and the error
    falls with the step as a fourth-order method's should (4 substeps: 1.8e-8), so the
    friction is integrated as the oracle's, not merely close to it.
    """
    arm = Puma560()
    b, cp, cn = (np.array(FRICTION[k]) for k in ('viscous', 'coulomb_pos', 'coulomb_neg'))
    tau = np.array([40.0, -60.0, 20.0])

    def rhs(_, y):
        q, v = y[:3], y[3:]
        f = b * v + np.where(v > 0, cp, cn) * np.tanh(v / COULOMB_EPS)
        return np.concatenate([v, arm.forward_dynamics(q, v, tau - f)])

    sol = solve_ivp(rhs, (0, 0.5), np.zeros(6), method='DOP853', rtol=1e-10, atol=1e-12)
    for substeps, tol in ((1, 1e-5), (4, 1e-7)):
        plant = Plant(drive=Drive.unlimited(**FRICTION), substeps=substeps)
        for _ in range(500):
            q, qd = plant.step(tau)
        np.testing.assert_allclose(q, sol.y[:3, -1], rtol=0, atol=tol)
    free = Plant(drive=Drive.unlimited())
    for _ in range(500):
        q_free, _ = free.step(tau)
    assert np.abs(q_free - q).max() > 0.05          # the friction is not negligible here


@pytest.mark.parametrize('delay', [1, 3])
def test_plant_applies_the_command_of_delay_steps_before(delay):
    plant = Plant(drive=Drive(delay=delay))
    commands = [np.array([k, -k, 0.5 * k], dtype=float) for k in range(1, 8)]
    applied = []
    for tau in commands:
        plant.step(tau)
        applied.append(plant.applied.copy())
    for k in range(delay, len(commands)):
        np.testing.assert_array_equal(applied[k], commands[k - delay])
    assert plant.events['holds'] == delay           # no command yet: the drive holds


def test_noise_and_quantisation_reach_the_controller_as_documented():
    """tau_k = compute(round((q_k + n_q) / quantum) * quantum, q'_k + n_qd, ref_k)."""
    sensor = Sensor(noise_q=1e-3, noise_qd=1e-2, quantum_q=2e-3, seed=7)
    res = simulate(SCN, 'pd', sensor=sensor, drive=Drive.unlimited(), torque_limits=BIG)
    noise = sensor.noise(1, len(res.t))[0]
    ctrl = ComputedTorqueController('pd', torque_limits=BIG)
    for k in (0, 10, 150, 299):
        q = np.round((res.q[k] + noise[k, :3]) / 2e-3) * 2e-3
        expected = ctrl.compute(q, res.qd[k] + noise[k, 3:], res.q_ref[k], res.qd_ref[k],
                                res.qdd_ref[k])
        np.testing.assert_allclose(res.tau[k], expected, rtol=1e-12, atol=1e-9)
    again = simulate(SCN, 'pd', sensor=sensor, drive=Drive.unlimited(), torque_limits=BIG)
    np.testing.assert_array_equal(res.tau, again.tau)            # seeded
    other = simulate(SCN, 'pd', sensor=Sensor(noise_q=1e-3, seed=8), drive=Drive.unlimited())
    assert not np.array_equal(res.tau, other.tau)


def test_the_options_are_recorded_in_the_settings():
    res = simulate(SCN, 'pd', drive=Drive(delay=2, **FRICTION), sensor=Sensor(noise_q=1e-4))
    assert res.settings['drive']['delay'] == 2
    assert res.settings['drive']['viscous'] == list(FRICTION['viscous'])
    assert res.settings['sensor']['noise_q'] == 1e-4


@pytest.mark.parametrize('kwargs, match', [
    ({'viscous': (-1.0, 0.0, 0.0)}, r'drive viscous must be finite and >= 0'),
    ({'delay': 0.5}, r'drive delay must be a whole number of ticks'),
    ({'delay': 101}, r'drive delay must be a whole number of ticks in 0..100'),
])
def test_bad_drive_options(kwargs, match):
    with pytest.raises(UserError, match=match):
        Drive(**kwargs)


def test_bad_sensor_options():
    with pytest.raises(UserError, match=r'sensor noise_q must be a finite number >= 0'):
        Sensor(noise_q=-1.0)


def test_real_arm_file_errors_are_one_line(tmp_path):
    bad = tmp_path / 'arm.yaml'
    bad.write_text('friction:\n  viscous: [1, 2, 3]\n  sticky: [1, 1, 1]\n')
    with pytest.raises(UserError, match=r"unknown key\(s\) \['sticky'\]"):
        load_real_arm(bad)
    bad.write_text('friction:\n  viscous: [1, -2, 3]\n')
    with pytest.raises(UserError, match=r'arm\.yaml: drive viscous must be'):
        load_real_arm(bad)
    with pytest.raises(UserError, match=r'cannot read the real-arm file'):
        load_real_arm(tmp_path / 'missing.yaml')
    bad.write_text('friction: [1, 2\n')
    with pytest.raises(UserError, match=r"real-arm file '.*arm\.yaml' is not valid YAML at "
                                        r'line \d+, column \d+') as e:
        load_real_arm(bad)
    assert '\n' not in str(e.value)


def test_the_shipped_set_loads_and_has_sources():
    arm = load_real_arm()
    assert arm.drive().has_friction and arm.delay == 1 and arm.payload == 2.5
    text = open(arm.source).read()
    assert 'Corke and Armstrong-Helouvry' in text and 'our choice' in text
