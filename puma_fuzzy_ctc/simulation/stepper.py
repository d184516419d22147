"""
The single-arm stepper `Plant`: one simulated arm behind its drive, tick by tick.

The ROS plant node's core. It advances with the same compiled tick as `simulate`
(`puma_fuzzy_ctc.simulation.drive.drive_tick`), so a lockstep ROS run reproduces an
offline run to rounding; a drive with a command delay queues the commands as there.
With ``engine='mujoco'`` the same drive (torque choice, clamp, safe reaction, stops) runs
around MuJoCo's RK4 instead (`puma_fuzzy_ctc.simulation.mujoco_engine`).
"""

import numpy as np

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model import dynamics as dyn
from puma_fuzzy_ctc.model.params import N_PARAMS, as_param_array
from puma_fuzzy_ctc.simulation.drive import (DEFAULT_DT, DEFAULT_SUBSTEPS, EVENTS, N_STATE,
                                             Drive, delayed_command, drive_tick)
from puma_fuzzy_ctc.simulation.tick import check_tick

__all__ = ['Plant', 'ENGINES', 'resolve_engine']

#: The plant's engines: the compiled closed form, or MuJoCo from the package's URDF.
ENGINES = ('closed_form', 'mujoco')


def resolve_engine(engine):
    """Return None for the compiled closed form, else a MuJoCo engine object."""
    if engine is None or (isinstance(engine, str) and engine == 'closed_form'):
        return None
    if isinstance(engine, str) and engine == 'mujoco':
        from puma_fuzzy_ctc.simulation.mujoco_engine import MujocoEngine
        return MujocoEngine()
    if hasattr(engine, 'run_batch') and hasattr(engine, 'to_dict'):
        return engine
    raise UserError(f'engine must be one of {ENGINES} (or a MujocoEngine); got {engine!r}')


class _Setting:
    """
    What `Plant.set_drive` sets, in one object.

    The drive, its array, the command-delay queue and its count, the MuJoCo model and
    data (and what the compiled tick takes of them: their addresses, the data's arrays).
    The plant node's parameter callback calls `Plant.set_drive` while its tick thread
    steps; a tick reads this object once, so it never mixes the arrays of two drives.
    """

    __slots__ = ('drive', 'd', 'queue', 'queued', 'mj', 'mj_tick', 'mj_args')

    def __init__(self, drive, mj):
        self.drive = drive
        self.d = drive.as_array()
        self.queue = np.zeros((drive.delay + 1, 3))
        self.queued = 0
        self.mj = mj
        if mj is not None:
            from puma_fuzzy_ctc.simulation.mujoco_engine import data_arrays
            from puma_fuzzy_ctc.simulation.mujoco_kernel import plant_tick
            model, data = mj
            self.mj_tick = plant_tick
            self.mj_args = (drive.has_friction, model._address, data._address,
                            *data_arrays(data))


class Plant:
    """
    A single simulated arm behind its drive, stepped tick by tick (the plant node's core).

    Parameters
    ----------
    params : None, str, ParameterSet or array_like, shape (34,)
        The plant's constants (nominal or a draw).
    q0, qd0 : array_like, shape (3,)
        Initial state.
    dt : float
        Tick length, s.
    substeps : int
        RK4 steps per tick (the same integrator as `simulate`).
    drive : Drive, optional
        Torque clamp, stops and hold law (default `Drive()`: the PUMA-560's limits).
    engine : {'closed_form', 'mujoco'} or MujocoEngine
        What integrates the arm (default the compiled closed form).

    Attributes
    ----------
    q, qd : ndarray, shape (3,)
        Current state (views, overwritten by later steps).
    applied : ndarray, shape (3,)
        Torque applied over the last tick (after the clamp, or the safe reaction's).
    events : dict
        Counters `EVENTS` since construction.

    """

    def __init__(self, params=None, q0=(0.0, 0.0, 0.0), qd0=(0.0, 0.0, 0.0), dt=DEFAULT_DT,
                 substeps=DEFAULT_SUBSTEPS, drive=None, engine='closed_form'):
        p = as_param_array(params)
        if p.shape != (N_PARAMS,):
            raise UserError(f'plant params must be one parameter vector; got {p.shape}')
        self.params = p
        self.dt, self.substeps = check_tick(dt, substeps)
        self.engine = resolve_engine(engine)
        self.set_drive(Drive() if drive is None else drive)
        self._x = np.full(N_STATE, np.nan)
        self._x[0:3] = dyn._joint_array('q0', q0)
        self._x[3:6] = dyn._joint_array('qd0', qd0)
        self.drive.check_pose('q0', self._x[0:3])
        self._xn = self._x.copy()
        self._tau = np.zeros(3)
        self.applied = np.zeros(3)
        self._events = np.zeros(len(EVENTS), dtype=np.int64)
        self.steps = 0

    def set_drive(self, drive):
        """Replace the drive's settings (takes effect on the next tick)."""
        if not isinstance(drive, Drive):
            raise UserError(f'drive must be a Drive; got {type(drive).__name__}')
        mj = None
        if self.engine is not None:     # damping and ranges are the model's: recompile
            model = self.engine.model(self.params, drive, self.dt, self.substeps)
            mj = (model, self.engine.mujoco.MjData(model))
        self._s = _Setting(drive, mj)   # one assignment: a tick sees the old or the new

    @property
    def drive(self):
        """Return the drive's settings (`Drive`)."""
        return self._s.drive

    @property
    def q(self):
        """Joint angles, rad."""
        return self._x[0:3]

    @property
    def qd(self):
        """Joint velocities, rad/s."""
        return self._x[3:6]

    @property
    def holding(self):
        """Whether the safe reaction is latched (it was the last tick's torque)."""
        return bool(np.isfinite(self._x[6]))

    @property
    def hold_pose(self):
        """Latched hold pose (NaN when the safe reaction is not on)."""
        return self._x[6:9].copy()

    @property
    def events(self):
        """Counters `EVENTS` since construction, as a dict of ints."""
        return {name: int(n) for name, n in zip(EVENTS, self._events)}

    @property
    def t(self):
        """Return the simulated time, s."""
        return self.steps * self.dt

    def step(self, tau):
        """
        Advance one tick with torque ``tau`` (3 floats, N m) held; returns (q, qd).

        The drive clamps ``tau`` and applies the stops; a non-finite ``tau`` is never
        integrated: the tick applies the safe reaction instead (counted as ``nonfinite``).
        With a command delay of D ticks, the tick applies the command given D steps
        earlier (the safe reaction until there is one).

        Raises
        ------
        FloatingPointError
            If the state would stop being finite or exceed `DIVERGENCE_LIMITS`; the state
            is left at its last good value.

        """
        st = self._s
        if st.drive.delay:
            due = delayed_command(st.queue, st.queued, tau, st.drive.delay, self._tau)
            st.queued += 1
            return self._advance(not due, st)
        self._tau[0], self._tau[1], self._tau[2] = tau[0], tau[1], tau[2]
        return self._advance(False, st)

    def hold(self):
        """Advance one tick under the safe reaction (command loss); returns (q, qd)."""
        return self._advance(True, self._s)

    def warm_up(self):
        """
        Run a commanded and a safe-reaction tick on scratch copies of the state.

        That loads the compiled kernels and makes MuJoCo's first-step allocations, so that
        the first real tick costs what the others do (the plant node calls it at
        configure; MuJoCo's first tick took 0.36 s otherwise, a 175 ms stall and 100
        brake ticks at the start of a 1 kHz run). The state, the last torque, the
        counters, the delay queue and the step count are left as they were.
        """
        tau = self._tau.copy()
        self._tau[:] = self.gravity()
        st = self._s
        try:
            if st.drive.delay:
                delayed_command(st.queue.copy(), st.queued, self._tau, st.drive.delay,
                                self._tau.copy())
            for hold in (False, True):
                self._tick(self._x.copy(), hold, self._xn.copy(), self.applied.copy(),
                           self._events.copy(), st)
        finally:
            self._tau[:] = tau

    def _tick(self, x, hold, x_new, applied, events, st):
        """Run one tick of drive ``st`` and the engine, ``x`` into ``x_new``; return ok."""
        if self.engine is None:
            return drive_tick(x, self._tau, hold, self.params, st.d, self.dt,
                              self.substeps, x_new, applied, events)
        coulomb, model, data, qpos, qvel, qfrc = st.mj_args
        return st.mj_tick(x, self._tau, hold, self.params, st.d, applied, events, coulomb,
                          self.substeps, model, data, qpos, qvel, qfrc, x_new)

    def _advance(self, hold, st):
        ok = self._tick(self._x, hold, self._xn, self.applied, self._events, st)
        if not ok:
            raise FloatingPointError(f'plant state diverged at t = {self.t:.3f} s')
        self._x, self._xn = self._xn, self._x
        self.steps += 1
        return self.q, self.qd

    def gravity(self):
        """Torque that holds the arm still at its current pose (the plant's own G)."""
        return dyn.gravity_terms(self._x[0], self._x[1], self._x[2], self.params)
