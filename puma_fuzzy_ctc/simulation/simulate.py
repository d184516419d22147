"""
Closed-loop simulation of the arm and a computed-torque controller at 1 kHz.

The controller runs as a digital controller: at each tick ``t_k = k dt`` it reads the state
and the reference at ``t_k`` and its torque is held constant over ``[t_k, t_k + dt)``. The
arm behind its drive advances with `puma_fuzzy_ctc.simulation.drive.drive_tick`: torque
clamp, ``substeps`` classical RK4 steps, hard stops, and the safe reaction in place of a
non-finite controller torque; a drive's friction and command delay and a `Sensor`'s noise
and quantisation are options (all off by default). With ``engine='mujoco'`` the same drive
runs around MuJoCo instead of the closed form (`mujoco_engine`). `Plant` (the ROS plant
node's core) advances with exactly the same compiled tick, so a lockstep ROS run
reproduces `simulate` to rounding.

One call simulates a whole batch: gain candidates and plant parameter draws broadcast
against each other (batch axes in front, then time, then joints). A batch element whose
state stops being finite or exceeds `DIVERGENCE_LIMITS` is frozen at its last good state
and reported in ``diverged``/``diverged_at``; it never fills the results with NaN.
"""

from dataclasses import dataclass, field

import numba
import numpy as np

from puma_fuzzy_ctc.model import dynamics as dyn
from puma_fuzzy_ctc.control.gains import Gains, default_gains
from puma_fuzzy_ctc.control.laws import ComputedTorqueController, ctc_torque
from puma_fuzzy_ctc.control.modes import mode_code
from puma_fuzzy_ctc.control.fuzzy import SET_NAMES
from puma_fuzzy_ctc.model.arrays import joint_vector
from puma_fuzzy_ctc.model.params import N_PARAMS, as_param_array
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.simulation.tick import check_tick
from puma_fuzzy_ctc.simulation.drive import (DEFAULT_DT, DEFAULT_SUBSTEPS, DIVERGENCE_LIMITS,
                                             EVENTS, N_STATE, Drive, delayed_command,
                                             drive_integrate, drive_torque)
from puma_fuzzy_ctc.simulation.sensor import Sensor, measure
from puma_fuzzy_ctc.simulation.stepper import ENGINES, Plant, resolve_engine

__all__ = ['Plant', 'simulate', 'SimResult', 'DEFAULT_DT', 'DEFAULT_SUBSTEPS',
           'DIVERGENCE_LIMITS', 'ENGINES']


_jit = numba.njit(cache=True, nogil=True)


@_jit
def control_tick(b, k, mode, x, noise, quantum, ref_q, ref_qd, ref_qdd, gains, table, p_nom,
                 limits, nonlinear, queue, delay, pb, drive, scratch, applied, ev):
    """
    Run the controller's half of tick ``k`` of run ``b``, the same for every engine.

    The sensor reads ``x``, the law computes the torque, the drive's queue delays it and the
    drive chooses and clamps what it applies (into ``applied``). ``scratch``: shape (4, 3).
    """
    mq, mqd, tau, cmd = scratch[0], scratch[1], scratch[2], scratch[3]
    measure(x, noise, b, k, quantum, mq, mqd)
    tau[0], tau[1], tau[2] = ctc_torque(mode, mq, mqd, ref_q[k], ref_qd[k], ref_qdd[k],
                                        gains, table, p_nom, limits, nonlinear)
    due = delayed_command(queue, k, tau, delay, cmd)
    drive_torque(x, cmd, not due, pb, drive, applied, ev)


@_jit
def _simulate_one(b, mode, q0, qd0, ref_q, ref_qd, ref_qdd, kp, kd, ku, table, p_nom, p_plant,
                  limits, nonlinear, drive, delay, noise, quantum, dt, substeps, q_out,
                  qd_out, tau_out, diverged_step, events):
    """Simulate batch element ``b``; element-wise copies only (no array expressions)."""
    x = np.full(N_STATE, np.nan)    # q, q', hold latch (drive state)
    x_new = np.empty(N_STATE)
    scratch = np.empty((4, 3))
    applied = np.empty(3)
    queue = np.zeros((delay + 1, 3))
    gains = np.empty((3, 3))
    for j in range(3):
        x[j] = q0[b, j]
        x[3 + j] = qd0[b, j]
        gains[0, j], gains[1, j], gains[2, j] = kp[b, j], kd[b, j], ku[b, j]
    pb = p_plant[b]
    ev = np.zeros(events.shape[1], dtype=np.int64)   # local: no sharing between threads
    diverged_step[b] = -1
    n_time = ref_q.shape[0]
    for k in range(n_time):
        for j in range(3):
            q_out[b, k, j] = x[j]
            qd_out[b, k, j] = x[3 + j]
        if diverged_step[b] >= 0:
            for j in range(3):
                tau_out[b, k, j] = 0.0
            continue
        control_tick(b, k, mode, x, noise, quantum, ref_q, ref_qd, ref_qdd, gains, table,
                     p_nom, limits, nonlinear, queue, delay, pb, drive, scratch, applied, ev)
        for j in range(3):
            tau_out[b, k, j] = applied[j]
        if k + 1 == n_time:
            break
        if drive_integrate(x, applied, pb, drive, dt, substeps, x_new, ev):
            for j in range(N_STATE):
                x[j] = x_new[j]
        else:
            diverged_step[b] = k + 1
    for i in range(ev.size):
        events[b, i] = ev[i]


@numba.njit(cache=True, nogil=True, parallel=True)
def _simulate_batch(mode, q0, qd0, ref_q, ref_qd, ref_qdd, kp, kd, ku, table, p_nom, p_plant,
                    limits, nonlinear, drive, delay, noise, quantum, dt, substeps, q_out,
                    qd_out, tau_out, diverged_step, events):
    for b in numba.prange(q0.shape[0]):
        _simulate_one(b, mode, q0, qd0, ref_q, ref_qd, ref_qdd, kp, kd, ku, table, p_nom,
                      p_plant, limits, nonlinear, drive, delay, noise, quantum, dt, substeps,
                      q_out, qd_out, tau_out, diverged_step, events)


@dataclass
class SimResult:
    """
    Trajectories of a batch of closed-loop runs.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Tick times, s.
    q, qd, tau : ndarray, shape (..., T, 3)
        Joint angles (rad), velocities (rad/s) and applied torques (N m) at the ticks;
        ``tau[..., k, :]`` is held over ``[t_k, t_k+1)``: the drive's torque (the
        controller's, clamped to the drive's limits, or the safe reaction's in place of a
        non-finite one).
    q_ref, qd_ref, qdd_ref : ndarray, shape (T, 3)
        The reference sampled at the ticks.
    diverged : ndarray of bool, shape (...)
    diverged_at : ndarray, shape (...)
        Time of divergence, s (``inf`` where the run did not diverge).
    torque_limits : ndarray, shape (3,)
    settings : dict
        Every setting needed to reproduce the run.
    events : dict of ndarray of int, shape (...)
        The drive's counts per run (`puma_fuzzy_ctc.simulation.drive.EVENTS`): ticks with a
        clamped torque (``clamped``), ticks ending with a joint at a stop (``stop_hits``),
        ticks of the safe reaction (``holds``) and non-finite controller torques replaced
        by it (``nonfinite``).

    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    qdd_ref: np.ndarray
    diverged: np.ndarray
    diverged_at: np.ndarray
    torque_limits: np.ndarray
    settings: dict = field(default_factory=dict)
    events: dict = field(default_factory=dict)

    @property
    def error(self):
        """Tracking error ``q_ref - q``, shape (..., T, 3)."""
        return self.q_ref - self.q


def _gain_batch(gains, mode):
    """Return kp, kd, ku arrays of shape (..., 3) from Gains, a mapping or arrays."""
    if gains is None:
        gains = default_gains(mode)
    if isinstance(gains, Gains):
        return gains.as_arrays()
    if isinstance(gains, dict):
        try:
            return (np.asarray(gains['kp'], float), np.asarray(gains['kd'], float),
                    np.asarray(gains.get('ku', 1.0), float) * np.ones(3))
        except KeyError as exc:
            raise UserError(f'gains mapping is missing {exc.args[0]!r}; give kp, kd '
                            f'(and ku for the fuzzy modes)') from None
    raise UserError('gains must be a Gains, a mapping of kp/kd/ku arrays, or None')


def _check_gain_array(name, arr):
    joint_vector(f'gain {name}', arr, batch=True, positive=True)


def _checked_timing(scenario, dt, substeps, duration):
    """Check the control period, the RK4 substeps and the duration; return the duration."""
    check_tick(dt, substeps)
    duration = scenario.duration if duration is None else float(duration)
    if not (np.isfinite(duration) and duration > 0):
        raise UserError(f'duration must be > 0; got {duration}')
    return duration


def _checked_gains_and_drive(gains, mode, drive):
    """Return the gain batches ``kp, kd, ku`` (checked) and the drive (default `Drive()`)."""
    kp, kd, ku = (np.asarray(g, dtype=float) for g in _gain_batch(gains, mode))
    for name, arr in (('kp', kp), ('kd', kd), ('ku', ku)):
        _check_gain_array(name, arr)
    drive = Drive() if drive is None else drive
    if not isinstance(drive, Drive):
        raise UserError(f'drive must be a Drive; got {type(drive).__name__}')
    return kp, kd, ku, drive


def _settings(mode, scenario, dt, substeps, drive, duration, batch, ctrl, q_start,
              qd_start, sensor, engine):
    """Every setting of a run, for `SimResult.settings` (written into every output)."""
    return {
        'mode': mode, 'scenario': scenario.to_dict(), 'dt': float(dt),
        'engine': engine.to_dict() if engine is not None else {'name': 'closed_form'},
        'substeps': int(substeps), 'integrator': (
            'rk4, torque held over each tick' if engine is None
            else 'mujoco mjINT_RK4, torque held over each tick'),
        'drive': drive.to_dict(), 'sensor': sensor.to_dict(),
        'duration': duration, 'batch_shape': list(batch), 'torque_limits': ctrl.limits.tolist(),
        'q0': np.asarray(q_start).tolist(), 'qd0': np.asarray(qd_start).tolist(),
        'rules': [[SET_NAMES[k] for k in row] for row in ctrl.table.tolist()],
        'model_free': ctrl.model_free,
    }


def simulate(scenario, mode='lyapunov', gains=None, plant=None, model=None,
             torque_limits=None, dt=DEFAULT_DT, substeps=DEFAULT_SUBSTEPS, q0=None, qd0=None,
             duration=None, rules=None, model_free=False, drive=None, sensor=None,
             engine='closed_form'):
    """
    Simulate a batch of closed loops on one scenario.

    Parameters
    ----------
    scenario : reference.Scenario
        Reference, start pose and duration.
    mode : {'pd', 'flc', 'lyapunov'}
        The control law.
    gains : Gains, mapping of arrays, or None
        ``kp``, ``kd``, ``ku`` of shape (..., 3): leading axes are batch axes (gain
        candidates). ``None``: the mode's defaults.
    plant : None, str, ParameterSet or array_like, shape (..., 34)
        The plant's parameters: a single vector or a batch of draws (batch axes broadcast
        with the gains'). ``None``: the nominal Armstrong set.
    model : None, str, ParameterSet or array_like, shape (34,)
        The controller's nominal model (default Armstrong 1986).
    torque_limits : array_like, shape (3,), optional
        The controller's saturation limits, N m (default the PUMA-560's).
    dt : float
        Control period, s.
    substeps : int
        RK4 steps per control period (default `DEFAULT_SUBSTEPS`, the plant node's too).
    q0, qd0 : array_like, shape (3,), optional
        Initial state (default: the scenario's start pose, at rest).
    duration : float, optional
        Overrides the scenario's duration, s.
    rules : None, str, Path or array_like, shape (7, 7), optional
        Rule table of the fuzzy modes (a table name, a rule file or a table; see
        `ComputedTorqueController`); ``None``: the mode's own table.
    model_free : bool
        Drop the nonlinear term (Coriolis, centrifugal, gravity) from the law.
    drive : Drive, optional
        The arm's drive: torque clamp, hard stops, safe reaction (default `Drive()`: the
        PUMA-560's torque limits and joint stops, as the plant node's defaults).
        ``Drive.unlimited()`` removes clamp and stops. Its friction and command delay
        (default none) are what a real arm adds.
    sensor : Sensor, optional
        Noise and encoder quantisation of the state the controller reads (default none).
    engine : {'closed_form', 'mujoco'} or MujocoEngine
        What integrates the arm: the compiled closed form of the controller's own model
        (default), or MuJoCo compiled from the package's URDF (`mujoco_engine`; a
        `MujocoEngine` carries a payload or scaled links). ``plant`` gives MuJoCo the
        motor inertias (armature) and the hold's gravity model only.

    Returns
    -------
    SimResult

    """
    code = mode_code(mode)
    duration = _checked_timing(scenario, dt, substeps, duration)
    ctrl = ComputedTorqueController(mode, torque_limits=torque_limits, model=model,
                                    rules=rules, model_free=model_free)
    kp, kd, ku, drive = _checked_gains_and_drive(gains, mode, drive)
    sensor = Sensor() if sensor is None else sensor
    if not isinstance(sensor, Sensor):
        raise UserError(f'sensor must be a Sensor; got {type(sensor).__name__}')
    engine = resolve_engine(engine)
    p_plant = as_param_array(plant)
    batch = np.broadcast_shapes(kp.shape[:-1], kd.shape[:-1], ku.shape[:-1],
                                p_plant.shape[:-1])
    n = int(np.prod(batch))

    def flat(a, width):
        return np.ascontiguousarray(np.broadcast_to(a, batch + (width,)).reshape(n, width))

    q_start = scenario.q0 if q0 is None else dyn._joint_array('q0', q0)
    qd_start = np.zeros(3) if qd0 is None else dyn._joint_array('qd0', qd0)
    drive.check_pose('q0', q_start)
    n_time = int(round(duration / dt)) + 1
    t = np.arange(n_time) * dt
    ref_q, ref_qd, ref_qdd = scenario.reference.sample(t)
    q_out, qd_out, tau_out = (np.empty((n, n_time, 3)) for _ in range(3))
    div, events = np.empty(n, dtype=np.int64), np.zeros((n, len(EVENTS)), dtype=np.int64)
    args = (code, flat(q_start, 3), flat(qd_start, 3), ref_q, ref_qd, ref_qdd, flat(kp, 3),
            flat(kd, 3), flat(ku, 3), ctrl.table, ctrl.model, flat(p_plant, N_PARAMS),
            ctrl.limits, not ctrl.model_free, drive.as_array(), drive.delay,
            sensor.noise(n, n_time), sensor.quantum_q, float(dt), int(substeps), q_out,
            qd_out, tau_out, div, events)
    (_simulate_batch if engine is None else engine.run_batch)(*args)
    diverged = div >= 0
    diverged_at = np.where(diverged, div * dt, np.inf)
    settings = _settings(mode, scenario, dt, substeps, drive, duration, batch, ctrl, q_start,
                         qd_start, sensor, engine)
    shape = batch + (n_time, 3)
    return SimResult(t, q_out.reshape(shape), qd_out.reshape(shape), tau_out.reshape(shape),
                     ref_q, ref_qd, ref_qdd, diverged.reshape(batch),
                     diverged_at.reshape(batch), ctrl.limits.copy(), settings,
                     {name: events[:, i].reshape(batch) for i, name in enumerate(EVENTS)})
