"""
Computed-torque control laws: PD-CTC, FLCTC and Lyapunov FLCTC behind one interface.

With the tracking error ``e = q_d - q`` and ``e' = q_d' - q'``, every mode computes::

    tau = sat( A_hat(q) (q_d'' + v) + N_hat(q, q') )

where ``A_hat`` and ``N_hat = B_hat [q'q'] + C_hat [q'^2] + G_hat`` are the controller's own
nominal model (kept apart from the plant's parameters), ``sat`` clips each joint to its
torque limit, and the outer loop ``v`` is

* ``pd``:       ``v = Kd e' + Kp e``
* ``flc``:      ``v = Ku F_std(Kp e, Kd e')``   (PD-like fuzzy table)
* ``lyapunov``: ``v = Ku F_lyap(Kp e, Kd e')``  (fuzzy-Lyapunov-synthesis table)
* ``fgs``:      ``v = Kp s_p(x1, x2) e + Kd s_d(x1, x2) e'`` (fuzzy gain-scheduled PD)

with per-joint gains. In ``fgs`` (our reading of the abstract's "FLCs at the input of the
PD controller to make the gains adaptive") two fuzzy maps of the same inference set the
PD gains from the error and its rate: ``x1 = Ku e`` and ``x2 = Ku (Kd / Kp) e'`` (both in
rad times Ku, 1/rad), and ``s = 2^(F / 6)`` scales a gain by 0.54 to 1.85. `FGS_KP_TABLE`
raises Kp with the error's size; `FGS_KD_TABLE` lowers Kd with the error's size and raises
it with the rate's (damping where the arm moves fast near the target). Both map the origin
to Z, so ``s = 1 + O(|e|)``: to first order fgs is the pd law with the same Kp, Kd.

The ``model_free`` option drops ``N_hat`` (Coriolis, centrifugal and gravity torques) and
keeps ``A_hat``: the paper's "model free" reading. No rclpy here: the controller node runs
these same objects.
"""

import math

import numba
import numpy as np

from puma_fuzzy_ctc.control.fuzzy import fuzzy_pd
from puma_fuzzy_ctc.control.gains import Gains, default_gains, load_gains
from puma_fuzzy_ctc.control.modes import MODES, mode_code
from puma_fuzzy_ctc.control.rules import resolve_rules, rule_table_for
from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model import dynamics as dyn
from puma_fuzzy_ctc.model.arrays import joint_vector
from puma_fuzzy_ctc.model.limits import TORQUE_LIMITS
from puma_fuzzy_ctc.model.params import N_PARAMS, as_param_array

__all__ = ['ComputedTorqueController', 'NonFiniteTorque', 'ctc_torque', 'torque_limit_array',
           # re-exported for existing importers; new code imports them from
           # puma_fuzzy_ctc.control (or control.gains / control.modes / control.rules)
           'MODES', 'TORQUE_LIMITS', 'Gains', 'default_gains', 'load_gains', 'mode_code',
           'rule_table_for']

_jit = numba.njit(cache=True, nogil=True)


class NonFiniteTorque(ArithmeticError):
    """The law gave a non-finite torque: an input (a state) beyond what the model can take."""


@_jit
def _clip(x, limit):
    """Saturate ``x`` to [-limit, limit]; NaN stays NaN so a caller can see bad input."""
    if x > limit:
        return limit
    if x < -limit:
        return -limit
    return x


def _fgs_table(kp):
    """Consequent table: set index 3 + the change by the error's and the rate's sizes."""
    size = np.abs(np.arange(-3, 4))
    step = size[:, None] + np.zeros(7, dtype=np.int64)[None, :] if kp else \
        -size[:, None] + size[None, :]
    return np.clip(3 + step, 0, 6).astype(np.int64)


#: fgs: Kp's factor by the error's size (rows x1 = Ku e): Z, PS, PM, PB from Z outward.
FGS_KP_TABLE = _fgs_table(True)
#: fgs: Kd's factor, down with the error's size and up with the rate's (columns x2).
FGS_KD_TABLE = _fgs_table(False)


@_jit
def _fgs_term(kp, kd, ku, e, f):
    """Outer loop of the fuzzy gain-scheduled PD for one joint."""
    x1 = ku * e
    x2 = ku * (kd / kp) * f
    sp = 2.0 ** (fuzzy_pd(x1, x2, FGS_KP_TABLE) / 6.0)
    sd = 2.0 ** (fuzzy_pd(x1, x2, FGS_KD_TABLE) / 6.0)
    return sp * kp * e + sd * kd * f


@_jit
def ctc_torque(mode, q, qd, r, rd, rdd, gains, table, p_nom, limits, nonlinear):
    """
    Saturated computed torque for one arm; returns a 3-tuple, N m.

    Parameters
    ----------
    mode : int
        0 pd, 1 flc, 2 lyapunov, 3 fgs (`mode_code`).
    q, qd, r, rd, rdd : arrays of shape (3,) or 3-tuples of floats
        Joint angles and rates, and the reference angle, rate and acceleration.
    gains : ndarray, shape (3, 3)
        Rows Kp, Kd, Ku; columns the joints (`Gains.as_matrix`).
    table : ndarray, shape (7, 7), int
        Rule table of the fuzzy modes (unused by pd).
    p_nom : ndarray, shape (34,)
        The controller's nominal model.
    limits : ndarray, shape (3,)
        Torque limits, N m.
    nonlinear : bool
        Add the nonlinear term N_hat (False: the model-free law ``A_hat (q_d'' + v)``).

    """
    e1, e2, e3 = r[0] - q[0], r[1] - q[1], r[2] - q[2]
    f1, f2, f3 = rd[0] - qd[0], rd[1] - qd[1], rd[2] - qd[2]
    if mode == 0:
        u1 = gains[1, 0] * f1 + gains[0, 0] * e1
        u2 = gains[1, 1] * f2 + gains[0, 1] * e2
        u3 = gains[1, 2] * f3 + gains[0, 2] * e3
    elif mode == 3:
        u1 = _fgs_term(gains[0, 0], gains[1, 0], gains[2, 0], e1, f1)
        u2 = _fgs_term(gains[0, 1], gains[1, 1], gains[2, 1], e2, f2)
        u3 = _fgs_term(gains[0, 2], gains[1, 2], gains[2, 2], e3, f3)
    else:
        u1 = gains[2, 0] * fuzzy_pd(gains[0, 0] * e1, gains[1, 0] * f1, table)
        u2 = gains[2, 1] * fuzzy_pd(gains[0, 1] * e2, gains[1, 1] * f2, table)
        u3 = gains[2, 2] * fuzzy_pd(gains[0, 2] * e3, gains[1, 2] * f3, table)
    a1, a2, a3 = rdd[0] + u1, rdd[1] + u2, rdd[2] + u3
    if nonlinear:
        t1, t2, t3 = dyn.inverse_terms(q[0], q[1], q[2], qd[0], qd[1], qd[2], a1, a2, a3,
                                       p_nom)
    else:
        t1, t2, t3 = dyn.mass_times(q[0], q[1], q[2], a1, a2, a3, p_nom)
    return _clip(t1, limits[0]), _clip(t2, limits[1]), _clip(t3, limits[2])


@_jit
def _ctc_batch(mode, q, qd, r, rd, rdd, gains, table, p_nom, limits, nonlinear, out):
    for n in range(q.shape[0]):
        out[n, 0], out[n, 1], out[n, 2] = ctc_torque(
            mode, q[n], qd[n], r[n], rd[n], rdd[n], gains[n], table, p_nom, limits,
            nonlinear)


def torque_limit_array(torque_limits=None):
    """Return checked torque limits, shape (3,), N m (default `TORQUE_LIMITS`)."""
    value = TORQUE_LIMITS if torque_limits is None else torque_limits
    return joint_vector('torque_limits', value, positive=True)


class ComputedTorqueController:
    """
    A computed-torque controller in one of the modes ``pd``, ``flc``, ``lyapunov``.

    Parameters
    ----------
    mode : {'pd', 'flc', 'lyapunov', 'fgs'}
    gains : Gains or mapping, optional
        Per-joint gains; the mode's defaults when omitted.
    torque_limits : array_like, shape (3,), optional
        Saturation limits, N m (default `TORQUE_LIMITS`).
    model : None, str, ParameterSet or array_like, shape (34,)
        The controller's nominal model parameters (default Armstrong 1986). It is never
        the plant's draw: that difference is the uncertainty under test.
    rules : None, str, Path or array_like, shape (7, 7), optional
        Rule table of the fuzzy modes: a table name (``flc``/``standard``, ``lyapunov``), a
        rule file (`control.rules`) or a table, for ``mode`` only (after `set_mode` to
        another mode that mode's own table serves); ``None``: each fuzzy mode's own table.
        Unused in ``pd`` and ``fgs`` (whose schedule tables are fixed).
    model_free : bool
        Drop the nonlinear term ``N_hat`` (Coriolis, centrifugal, gravity) from the law,
        keeping the inertia matrix ``A_hat``.

    """

    def __init__(self, mode='lyapunov', gains=None, torque_limits=None, model=None,
                 rules=None, model_free=False):
        self._code = mode_code(mode)
        self.mode = mode
        self._custom_rules = None if rules is None else resolve_rules(rules, mode)
        self._rules_mode = mode   # a custom table is for the mode it was given with only
        self.table = self._table_for(mode)
        self.set_gains(default_gains(mode) if gains is None else gains)
        self.limits = torque_limit_array(torque_limits)
        p = as_param_array(model)
        if p.shape != (N_PARAMS,):
            raise UserError(f'model must be a single parameter vector; got shape {p.shape}')
        self.model = p
        self.model_free = bool(model_free)

    def _table_for(self, mode):
        if self._custom_rules is not None and mode == self._rules_mode:
            return self._custom_rules
        return rule_table_for(mode)

    def set_gains(self, gains):
        """Replace the gains (a `Gains` or a mapping with kp, kd, ku)."""
        gains = gains if isinstance(gains, Gains) else Gains.from_dict(gains)
        self.gains = gains
        self._gains = gains.as_matrix()

    def set_mode(self, mode):
        """Switch mode; takes effect on the next call (a custom table serves its own mode)."""
        self._code = mode_code(mode)
        self.mode = mode
        self.table = self._table_for(mode)

    def set_rules(self, rules):
        """Replace the current mode's rule table (see ``rules`` above); checked first."""
        table = None if rules is None else resolve_rules(rules, self.mode)
        self._custom_rules = table
        self._rules_mode = self.mode
        self.table = self._table_for(self.mode)

    def compute(self, q, qd, q_ref, qd_ref, qdd_ref):
        """
        Torque for one arm; the 1 kHz path (no input checks; the output is checked).

        Parameters
        ----------
        q, qd, q_ref, qd_ref, qdd_ref : float arrays of shape (3,) or 3-tuples of floats
            (a list is converted to a tuple first).

        Returns
        -------
        tuple of 3 floats
            Saturated joint torques, N m.

        Raises
        ------
        NonFiniteTorque
            If a torque is not finite (an input beyond what the model can take, e.g. a
            velocity of 1e200): such a torque is never returned. Not a `UserError`: a
            hostile state causes it, not a user's mistake (the control step counts it).

        """
        if type(q) is list or type(qd) is list:
            q, qd = tuple(q), tuple(qd)
        if type(q_ref) is list or type(qd_ref) is list or type(qdd_ref) is list:
            q_ref, qd_ref, qdd_ref = tuple(q_ref), tuple(qd_ref), tuple(qdd_ref)
        tau = ctc_torque(self._code, q, qd, q_ref, qd_ref, qdd_ref, self._gains, self.table,
                         self.model, self.limits, not self.model_free)
        if not (math.isfinite(tau[0]) and math.isfinite(tau[1]) and math.isfinite(tau[2])):
            raise NonFiniteTorque(f'the {self.mode} law gave a non-finite torque {tau} for '
                                  f"q={q}, q'={qd}, q_ref={q_ref}: an input is out of range")
        return tau

    def __call__(self, q, qd, q_ref, qd_ref, qdd_ref):
        """Batched torque: every argument array_like of shape (..., 3); returns (..., 3)."""
        arrays = [joint_vector(name, value, batch=True) for name, value in (
            ('q', q), ('qd', qd), ('q_ref', q_ref), ('qd_ref', qd_ref), ('qdd_ref', qdd_ref))]
        shape = np.broadcast_shapes(*(a.shape for a in arrays))
        flat = [np.ascontiguousarray(np.broadcast_to(a, shape)).reshape(-1, 3) for a in arrays]
        n = flat[0].shape[0]
        out = np.empty((n, 3))
        gains = np.ascontiguousarray(np.broadcast_to(self._gains, (n, 3, 3)))
        _ctc_batch(self._code, *flat, gains, self.table, self.model, self.limits,
                   not self.model_free, out)
        return out.reshape(shape)
