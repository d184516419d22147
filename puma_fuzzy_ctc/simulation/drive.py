"""
The drive: what the arm's amplifiers and mechanics do with a torque over one tick.

One compiled tick (`drive_tick`) is shared by the batched offline simulation (`simulate`)
and the single-arm stepper `Plant` that the ROS plant node runs, so an offline run has the
same torque clamp, hard stops and safe reaction as the node. In order, a tick:

1. takes the commanded torque, or the **safe reaction** when the caller asks for it
   (command loss) or when the command is not finite (counted as ``nonfinite``; the drive
   never integrates a non-finite torque);
2. clamps every joint's torque to the drive's limits (counted as ``clamped``);
3. integrates the rigid-body dynamics over the tick with the torque held, ``substeps``
   classical RK4 steps (joint friction, when the drive has any, inside the derivative),
   then applies the **hard stops**: a joint past a stop is put back
   on it and its velocity into the stop zeroed (an inelastic mechanical stop; motion away
   from the stop is free). Like the torque, the stops act at the tick's resolution, so the
   contact does not depend on ``substeps``. A tick that ends with a joint at a stop counts
   as ``stop_hits``.

Safe reaction (a drive that loses its commands brakes and holds): at its onset the drive
latches the pose ``q_h``; while it lasts it applies

    tau = G(q) + Kp (q_h - q) - Kd q'      (clamped to the torque limits)

with the plant's own gravity torque G, i.e. gravity compensation plus a critically damped
PD hold about the latched pose. The defaults `HOLD_KP`, `HOLD_KD` put the hold's natural
frequency near 10 rad/s on every joint (docs/drive.md); the latch is released by the next
applied command. Measured (docs/reliability.md): an arm moving at about 1.9 rad/s whose
commands stop stays within 0.13 rad of where it was and comes to rest.

What a real arm adds (all zero by default; docs/drive.md, config/puma560_real_arm.yaml):
**joint friction** ``F_j = B_j q'_j + Tc_j tanh(q'_j / COULOMB_EPS)`` with ``Tc_j`` the
Coulomb torque for the sign of ``q'_j`` (``coulomb_pos``, ``coulomb_neg``; the smoothing is
ours, so that RK4 stays accurate at 1 ms) opposing the motor torque, and a **command
delay** of whole ticks (the drive applies the command it received ``delay`` ticks earlier
and holds until it has one; `delayed_command`). The sensor's effects (noise,
quantisation) are `puma_fuzzy_ctc.simulation.sensor`'s; the engine that integrates
(closed form here, MuJoCo in `puma_fuzzy_ctc.simulation.mujoco_engine`) is the only
thing that differs between plants.
"""

from dataclasses import dataclass

import numba
import numpy as np

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model import dynamics as dyn
from puma_fuzzy_ctc.model.limits import POSITION_LIMITS, TORQUE_LIMITS

__all__ = ['Drive', 'drive_tick', 'drive_torque', 'drive_integrate',
           'delayed_command', 'apply_stops', 'friction_torque', 'DEFAULT_DT',
           'DEFAULT_SUBSTEPS', 'DIVERGENCE_LIMITS', 'HOLD_KP', 'HOLD_KD', 'EVENTS', 'N_DRIVE',
           'N_STATE', 'COULOMB_EPS', 'MAX_DELAY']

DEFAULT_DT = 1e-3
#: RK4 steps per 1 ms tick, for the offline simulation and the plant node alike. Measured
#: (docs/drive.md, test_drive.py): 4 instead of 1 changes the error metrics of the default
#: scenarios by at most 5e-12 relative; a hard-stop contact happens on the same tick and the
#: state differs from 16 steps per tick by under 5e-10; 4 steps double the CPU time.
DEFAULT_SUBSTEPS = 1
#: |q| (rad) and |q'| (rad/s) beyond which a state counts as diverged.
DIVERGENCE_LIMITS = (100.0, 1000.0)
#: Safe reaction's stiffness, N m/rad: a_jj(0) w^2 with the inertia diagonal at the zero
#: pose (3.93, 6.77, 1.16 kg m^2) and w = 10 rad/s, rounded.
HOLD_KP = (400.0, 700.0, 120.0)
#: Safe reaction's damping, N m s/rad: 2 a_jj(0) w (critical damping at the zero pose).
HOLD_KD = (80.0, 140.0, 24.0)
#: Event counters of a drive, in this order (an int64 array of length 4).
EVENTS = ('clamped', 'stop_hits', 'holds', 'nonfinite')
#: Length of a drive record: torque limits, lower stops, upper stops, hold Kp, hold Kd,
#: viscous friction, Coulomb friction for q' > 0 and for q' < 0.
N_DRIVE = 24
#: Velocity scale of the smoothed Coulomb friction, rad/s (ours): below it the friction
#: torque grows linearly, so the derivative stays smooth enough for RK4 at 1 ms.
COULOMB_EPS = 0.01
#: Longest command delay a drive accepts, ticks.
MAX_DELAY = 100
#: Length of a drive state: q, q', the latched hold pose (NaN: no hold latched).
N_STATE = 9

_CLAMPED, _STOP_HITS, _HOLDS, _NONFINITE = 0, 1, 2, 3
_TAU, _LO, _HI, _KP, _KD, _B, _CP, _CN = 0, 3, 6, 9, 12, 15, 18, 21

_jit = numba.njit(cache=True, nogil=True)
#: The tick's parts are inlined into their callers (numba IR inlining): as separate calls
#: they cost the batched simulation 25-45 % more CPU time (measured, docs/drive.md).
_inline = numba.njit(cache=True, nogil=True, inline='always')


def _triple(name, value, positive=True):
    arr = np.asarray(value, dtype=float)
    if arr.shape == ():
        arr = np.full(3, float(arr))
    if arr.shape != (3,) or np.any(np.isnan(arr)):
        raise UserError(f'drive {name} must be 3 numbers; got {value!r}')
    if positive and np.any(arr <= 0):
        raise UserError(f'drive {name} must be > 0 on every joint; got {value!r}')
    return tuple(float(x) for x in arr)


@dataclass(frozen=True)
class Drive:
    """
    The drive's settings: torque clamp, hard stops and the safe reaction's hold law.

    Parameters
    ----------
    torque_limits : 3 floats
        Every applied torque is clamped to ``[-limit, limit]``, N m (may be ``inf``).
    position_lower, position_upper : 3 floats
        Hard stops, rad (``-inf``/``inf``: no stop).
    hold_kp : 3 floats
        Safe reaction's stiffness about the latched pose, N m/rad (>= 0).
    hold_kd : 3 floats
        Safe reaction's velocity damping, N m s/rad (>= 0).
    viscous : 3 floats
        Viscous joint friction B, N m s/rad (>= 0; default none).
    coulomb_pos, coulomb_neg : 3 floats
        Coulomb friction torque while the joint turns forwards / backwards, N m (>= 0, a
        magnitude; it opposes the motion; default none).
    delay : int
        Ticks between a command's arrival and its application (0..`MAX_DELAY`).

    """

    torque_limits: tuple = TORQUE_LIMITS
    position_lower: tuple = tuple(lo for lo, _ in POSITION_LIMITS)
    position_upper: tuple = tuple(hi for _, hi in POSITION_LIMITS)
    hold_kp: tuple = HOLD_KP
    hold_kd: tuple = HOLD_KD
    viscous: tuple = (0.0, 0.0, 0.0)
    coulomb_pos: tuple = (0.0, 0.0, 0.0)
    coulomb_neg: tuple = (0.0, 0.0, 0.0)
    delay: int = 0

    def __post_init__(self):
        """Check and normalise every field (one-line `UserError` naming the field)."""
        set_ = object.__setattr__
        set_(self, 'torque_limits', _triple('torque_limits', self.torque_limits))
        set_(self, 'position_lower', _triple('position_lower', self.position_lower, False))
        set_(self, 'position_upper', _triple('position_upper', self.position_upper, False))
        if not (isinstance(self.delay, (int, np.integer)) and 0 <= self.delay <= MAX_DELAY):
            raise UserError(f'drive delay must be a whole number of ticks in 0..{MAX_DELAY}; '
                            f'got {self.delay!r}')
        set_(self, 'delay', int(self.delay))
        for name in ('hold_kp', 'hold_kd', 'viscous', 'coulomb_pos', 'coulomb_neg'):
            value = _triple(name, getattr(self, name), False)
            if not all(0.0 <= x < float('inf') for x in value):
                raise UserError(f'drive {name} must be finite and >= 0; got {value!r}')
            set_(self, name, value)
        if not all(lo < hi for lo, hi in zip(self.position_lower, self.position_upper)):
            raise UserError('drive position_lower must be below position_upper on every '
                            f'joint; got {self.position_lower} and {self.position_upper}')

    @classmethod
    def unlimited(cls, **overrides):
        """Make a drive without torque clamp or stops (for checks of the integrator)."""
        inf = float('inf')
        kw = {'torque_limits': (inf,) * 3, 'position_lower': (-inf,) * 3,
              'position_upper': (inf,) * 3, **overrides}
        return cls(**kw)

    def check_pose(self, name, q):
        """Raise `UserError` unless every joint of ``q`` (shape (..., 3)) is within the stops."""
        q = np.asarray(q, dtype=float)
        lo, hi = np.array(self.position_lower), np.array(self.position_upper)
        if np.any(q < lo) or np.any(q > hi):
            raise UserError(f'{name} {np.round(q, 6).tolist()} is outside the drive\'s stops '
                            f'{list(zip(self.position_lower, self.position_upper))} rad; start '
                            'within them')

    @property
    def has_friction(self):
        """Whether any joint has friction."""
        return any(self.viscous + self.coulomb_pos + self.coulomb_neg)

    def as_array(self):
        """Return the record the compiled kernels take, shape (`N_DRIVE`,)."""
        return np.array(self.torque_limits + self.position_lower + self.position_upper
                        + self.hold_kp + self.hold_kd + self.viscous + self.coulomb_pos
                        + self.coulomb_neg, dtype=float)

    def to_dict(self):
        """Return the settings as plain lists, for a run's settings record."""
        out = {'torque_limits': list(self.torque_limits),
               'position_lower': list(self.position_lower),
               'position_upper': list(self.position_upper),
               'hold_kp': list(self.hold_kp), 'hold_kd': list(self.hold_kd),
               'viscous': list(self.viscous), 'coulomb_pos': list(self.coulomb_pos),
               'coulomb_neg': list(self.coulomb_neg), 'delay': self.delay}
        if self.has_friction:
            out['coulomb_eps'] = COULOMB_EPS
        return out


# --- compiled kernels --------------------------------------------------------------------

@_jit
def coulomb_torque(v, d, j):
    """Smoothed Coulomb friction torque of joint ``j`` at velocity ``v``, N m."""
    tc = d[_CP + j] if v > 0.0 else d[_CN + j]
    return tc * np.tanh(v / COULOMB_EPS)


@_jit
def friction_torque(v, d, j):
    """Friction torque of joint ``j`` at velocity ``v`` (viscous + smoothed Coulomb), N m."""
    return d[_B + j] * v + coulomb_torque(v, d, j)


@_inline
def _accel(q1, q2, q3, v1, v2, v3, t1, t2, t3, p, d, fr):
    """Return q'' under torque t minus the drive's friction (``fr``: whether it has any)."""
    if fr:
        t1 = t1 - friction_torque(v1, d, 0)
        t2 = t2 - friction_torque(v2, d, 1)
        t3 = t3 - friction_torque(v3, d, 2)
    return dyn.forward_terms(q1, q2, q3, v1, v2, v3, t1, t2, t3, p)


@_jit
def _rk4_step(q1, q2, q3, v1, v2, v3, t1, t2, t3, p, d, fr, h):
    """One classical RK4 step of length ``h`` with the torque held; returns (q, q') 6-tuple."""
    a1, a2, a3 = _accel(q1, q2, q3, v1, v2, v3, t1, t2, t3, p, d, fr)
    bv1, bv2, bv3 = v1 + 0.5 * h * a1, v2 + 0.5 * h * a2, v3 + 0.5 * h * a3
    b1, b2, b3 = _accel(q1 + 0.5 * h * v1, q2 + 0.5 * h * v2, q3 + 0.5 * h * v3,
                        bv1, bv2, bv3, t1, t2, t3, p, d, fr)
    cv1, cv2, cv3 = v1 + 0.5 * h * b1, v2 + 0.5 * h * b2, v3 + 0.5 * h * b3
    c1, c2, c3 = _accel(q1 + 0.5 * h * bv1, q2 + 0.5 * h * bv2, q3 + 0.5 * h * bv3,
                        cv1, cv2, cv3, t1, t2, t3, p, d, fr)
    dv1, dv2, dv3 = v1 + h * c1, v2 + h * c2, v3 + h * c3
    d1, d2, d3 = _accel(q1 + h * cv1, q2 + h * cv2, q3 + h * cv3,
                        dv1, dv2, dv3, t1, t2, t3, p, d, fr)
    return (q1 + h / 6.0 * (v1 + 2.0 * bv1 + 2.0 * cv1 + dv1),
            q2 + h / 6.0 * (v2 + 2.0 * bv2 + 2.0 * cv2 + dv2),
            q3 + h / 6.0 * (v3 + 2.0 * bv3 + 2.0 * cv3 + dv3),
            v1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
            v2 + h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
            v3 + h / 6.0 * (a3 + 2.0 * b3 + 2.0 * c3 + d3))


@_jit
def _stop(x, v, lo, hi):
    """Inelastic hard stop of one joint: returns (position, velocity, at_stop)."""
    if x < lo:
        return lo, (0.0 if v < 0.0 else v), True
    if x > hi:
        return hi, (0.0 if v > 0.0 else v), True
    return x, v, False


@_jit
def _safe_torque(x, p, d, out):
    """Hold torque G(q) + Kp (q_h - q) - Kd q' into ``out`` (unclamped); latches q_h."""
    if not (x[6] == x[6]):  # no pose latched yet: the reaction starts here
        x[6], x[7], x[8] = x[0], x[1], x[2]
    g1, g2, g3 = dyn.gravity_terms(x[0], x[1], x[2], p)
    out[0] = g1 + d[_KP] * (x[6] - x[0]) - d[_KD] * x[3]
    out[1] = g2 + d[_KP + 1] * (x[7] - x[1]) - d[_KD + 1] * x[4]
    out[2] = g3 + d[_KP + 2] * (x[8] - x[2]) - d[_KD + 2] * x[5]


@_inline
def drive_torque(x, tau, hold, p, d, applied, events):
    """
    Choose and clamp the torque of one tick (the first half of `drive_tick`).

    The command ``tau``, or the safe reaction when ``hold`` or when ``tau`` is not finite;
    then the clamp. Arguments as `drive_tick`'s.
    """
    if not hold and not (np.isfinite(tau[0]) and np.isfinite(tau[1])
                         and np.isfinite(tau[2])):
        events[_NONFINITE] += 1
        hold = True
    if hold:
        events[_HOLDS] += 1
        _safe_torque(x, p, d, applied)
    else:
        x[6] = x[7] = x[8] = np.nan
        applied[0], applied[1], applied[2] = tau[0], tau[1], tau[2]
    clamped = False
    for j in range(3):
        m = d[_TAU + j]
        if applied[j] > m:
            applied[j], clamped = m, True
        elif applied[j] < -m:
            applied[j], clamped = -m, True
    if clamped:
        events[_CLAMPED] += 1


@_inline
def drive_integrate(x, applied, p, d, dt, substeps, x_new, events):
    """
    Integrate one tick with ``applied`` held, then apply the stops.

    The second half of `drive_tick` (arguments and result as there).
    """
    h = dt / substeps
    q1, q2, q3, v1, v2, v3 = x[0], x[1], x[2], x[3], x[4], x[5]
    t1, t2, t3 = applied[0], applied[1], applied[2]
    fr = False
    for i in range(_B, N_DRIVE):
        fr = fr or d[i] != 0.0
    for _ in range(substeps):
        q1, q2, q3, v1, v2, v3 = _rk4_step(q1, q2, q3, v1, v2, v3, t1, t2, t3, p, d, fr, h)
    return apply_stops(x, q1, q2, q3, v1, v2, v3, d, x_new, events)


@_jit
def apply_stops(x, q1, q2, q3, v1, v2, v3, d, x_new, events):
    """
    Put the integrated state (q1..v3) through the hard stops into ``x_new``.

    Shared by both engines: the latch is copied from ``x``; returns whether the new state
    is within `DIVERGENCE_LIMITS` (as `drive_tick`).
    """
    q1, v1, s1 = _stop(q1, v1, d[_LO], d[_HI])
    q2, v2, s2 = _stop(q2, v2, d[_LO + 1], d[_HI + 1])
    q3, v3, s3 = _stop(q3, v3, d[_LO + 2], d[_HI + 2])
    if s1 or s2 or s3:
        events[_STOP_HITS] += 1
    x_new[0], x_new[1], x_new[2], x_new[3], x_new[4], x_new[5] = q1, q2, q3, v1, v2, v3
    x_new[6], x_new[7], x_new[8] = x[6], x[7], x[8]
    qmax, vmax = DIVERGENCE_LIMITS
    return (abs(q1) <= qmax and abs(q2) <= qmax and abs(q3) <= qmax
            and abs(v1) <= vmax and abs(v2) <= vmax and abs(v3) <= vmax)


@_jit
def drive_tick(x, tau, hold, p, d, dt, substeps, x_new, applied, events):
    """
    Run one tick of the drive: choose the torque, clamp it, integrate with the stops.

    Parameters
    ----------
    x : ndarray, shape (9,)
        State: q, q', latched hold pose (NaN when no hold is latched). The latch is
        updated in place (set at the safe reaction's onset, cleared by a command).
    tau : ndarray, shape (3,)
        Commanded torque, N m (ignored when ``hold``; a non-finite one means a hold).
    hold : bool
        True: apply the safe reaction (command loss).
    p : ndarray, shape (34,)
        The plant's parameters.
    d : ndarray, shape (24,)
        `Drive.as_array` record.
    dt : float
        Tick length, s.
    substeps : int
        RK4 steps per tick.
    x_new : ndarray, shape (9,)
        Receives the state after the tick (latch copied).
    applied : ndarray, shape (3,)
        Receives the torque applied over the tick.
    events : ndarray of int64, shape (4,)
        Counters `EVENTS`, incremented.

    Returns
    -------
    bool
        Whether the new state is finite and within `DIVERGENCE_LIMITS` (when False the
        caller keeps ``x``).

    """
    drive_torque(x, tau, hold, p, d, applied, events)
    return drive_integrate(x, applied, p, d, dt, substeps, x_new, events)


@_jit
def delayed_command(queue, k, tau, delay, out):
    """
    Push the command of tick ``k`` into the drive's queue; return whether one is due.

    ``queue`` has shape (delay + 1, 3); ``out`` receives the command of tick ``k - delay``
    when there is one (False before: the drive holds until its first command arrives).
    """
    n = queue.shape[0]
    slot = k % n
    queue[slot, 0], queue[slot, 1], queue[slot, 2] = tau[0], tau[1], tau[2]
    if k < delay:
        return False
    due = (k - delay) % n
    out[0], out[1], out[2] = queue[due, 0], queue[due, 1], queue[due, 2]
    return True


def __getattr__(name):
    """`Plant` lives in `puma_fuzzy_ctc.simulation.stepper`; kept importable from here."""
    if name == 'Plant':
        from puma_fuzzy_ctc.simulation.stepper import Plant
        return Plant
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')
