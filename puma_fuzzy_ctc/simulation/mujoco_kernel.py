"""
MuJoCo's step called from compiled code: the engine's tick and its closed-loop run in numba.

A tick of the MuJoCo plant is the drive's torque, MuJoCo's RK4 and the drive's stops. Done
from Python, the glue between them (three numba calls, MuJoCo's array properties, the
binding's call) cost more than MuJoCo's step itself: 73 us a tick offline against 8 us for
``mj_step`` (docs/drive.md). Here one compiled function does the whole tick, calling
``mj_step`` of the library the ``mujoco`` package loaded through ctypes (numba calls a
ctypes function directly, without the GIL); the model and data are passed as the addresses
the bindings give (``_address``) and the data's ``qpos``, ``qvel`` and ``qfrc_applied`` as
the bindings' array views, which the same call reads and writes. The arithmetic is the
Python version's, operation for operation, so the trajectories are the same to the bit
(test_mujoco_engine.py).

Two costs of the choice: the functions hold a library address, so numba cannot cache them
and compiles them in each process on first use (about a second; the plant node does it at
configure, in `Plant.warm_up`); and a MuJoCo error (``mju_error``: an arena too small, which
a three-joint model without contacts does not reach) raised inside the call cannot become a
Python exception. MuJoCo's warnings (an unstable state) are only counted and logged by
MuJoCo; the drive's stops check the state after every step.
"""

import ctypes
from pathlib import Path

import numba
import numpy as np

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.simulation.drive import N_STATE, apply_stops, coulomb_torque, drive_torque
from puma_fuzzy_ctc.simulation.simulate import control_tick

__all__ = ['engine_tick', 'plant_tick', 'closed_loop_run', 'mj_step_function']

_CP, _CN = 18, 21       # the drive record's Coulomb fields (drive.N_DRIVE layout)


def mj_step_function():
    """Return ``mj_step`` of the MuJoCo library the ``mujoco`` package has loaded (ctypes)."""
    import mujoco
    libs = sorted(Path(mujoco.__file__).parent.glob('libmujoco.so*'))
    if not libs:
        raise UserError(f'the MuJoCo engine calls libmujoco.so, which is not beside '
                        f'{mujoco.__file__}: reinstall the PyPI wheel (pip install '
                        '--force-reinstall mujoco) or use the closed_form engine')
    fn = ctypes.CDLL(str(libs[0])).mj_step     # the loaded library: dlopen returns it
    fn.argtypes = (ctypes.c_uint64, ctypes.c_uint64)   # (const mjModel*, mjData*)
    fn.restype = None
    return fn


_mj_step = mj_step_function()
_kernel = numba.njit(cache=False, nogil=True)      # holds a library address: no cache


@_kernel
def engine_tick(x, applied, d, coulomb, substeps, model, data, qpos, qvel, qfrc, x_new, ev):
    """
    Integrate one tick from ``x`` with ``applied`` held, then the drive's stops.

    ``model``, ``data``: the addresses of MuJoCo's model and data; ``qpos``, ``qvel``,
    ``qfrc``: the data's arrays. With ``coulomb`` the smoothed Coulomb torque at the tick's
    start is held over the tick. Returns whether the new state (in ``x_new``) is good.
    """
    for j in range(3):
        qpos[j] = x[j]
        qvel[j] = x[3 + j]
        qfrc[j] = applied[j]
    if coulomb:     # the closed form's Coulomb term (MuJoCo's damping is the viscous one)
        for j in range(3):
            qfrc[j] -= coulomb_torque(x[3 + j], d, j)
    for _ in range(substeps):
        _mj_step(model, data)
    return apply_stops(x, qpos[0], qpos[1], qpos[2], qvel[0], qvel[1], qvel[2], d, x_new, ev)


@_kernel
def plant_tick(x, tau, hold, p, d, applied, events, coulomb, substeps, model, data, qpos,
               qvel, qfrc, x_new):
    """Run a plant tick on MuJoCo: the drive's torque for ``tau`` (or its hold), the step."""
    drive_torque(x, tau, hold, p, d, applied, events)
    return engine_tick(x, applied, d, coulomb, substeps, model, data, qpos, qvel, qfrc,
                       x_new, events)


@_kernel
def closed_loop_run(b, law, sensed, gains, x, pb, d, delay, substeps, mj, arrays, q_out,
                    qd_out, tau_out, diverged_step, ev):
    """
    Run batch element ``b`` closed loop on MuJoCo from state ``x`` (as `simulate` does).

    ``law``: (mode, table, p_nom, limits, nonlinear); ``sensed``: (noise, quantum, ref_q,
    ref_qd, ref_qdd); ``mj``: the (model, data) addresses; ``arrays``: (qpos, qvel,
    qfrc_applied) of the data.
    """
    mode, table, p_nom, limits, nonlinear = law
    noise, quantum, ref_q, ref_qd, ref_qdd = sensed
    # the loop is `simulate._simulate_one`'s with MuJoCo's step: the closed form's loop
    # calling a shared, inlined per-tick function ran 2-20 % slower (measured against the
    # loop as it is, in one process), so the two loops are written out each
    qpos, qvel, qfrc = arrays
    x_new = np.empty(N_STATE)
    scratch = np.empty((4, 3))
    applied = np.zeros(3)
    queue = np.zeros((delay + 1, 3))
    coulomb = False
    for j in range(3):
        coulomb = coulomb or d[_CP + j] != 0.0 or d[_CN + j] != 0.0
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
                     p_nom, limits, nonlinear, queue, delay, pb, d, scratch, applied, ev)
        for j in range(3):
            tau_out[b, k, j] = applied[j]
        if k + 1 == n_time:
            break
        if engine_tick(x, applied, d, coulomb, substeps, mj[0], mj[1], qpos, qvel, qfrc,
                       x_new, ev):
            for j in range(N_STATE):
                x[j] = x_new[j]
        else:
            diverged_step[b] = k + 1
