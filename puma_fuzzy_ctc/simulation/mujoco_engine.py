"""
MuJoCo behind the drive: a plant that is not the controller's own model.

`MujocoEngine` compiles the package's URDF (``urdf/puma560.urdf``, the file the hardware
swap ships, so the link parameters have one source) with MuJoCo at start-up and integrates
the arm with MuJoCo's RK4 (``mjINT_RK4``, ``dt / substeps`` per step). Everything else is
the drive's (`puma_fuzzy_ctc.simulation.drive`): the controller's half of a tick
(`simulate.control_tick`: sensor, law, command delay, safe reaction, torque clamp) and the
hard stops after it (`drive.apply_stops`) are the same compiled functions as the closed
form's; the engine is the only thing that differs. Choices, each for that reason:

- the motor inertias Im1..Im3 of the plant's parameter vector are the joints' armature
  (URDF cannot carry them);
- the joint ranges are set to the drive's stops, and MuJoCo's own soft limit constraint
  (its whole constraint solver: the URDF has no collision geometry) is disabled: the
  drive's inelastic stops act, as on the closed form;
- viscous friction is MuJoCo's joint damping (inside its RK4); the smoothed Coulomb torque
  is evaluated at the tick's start and held over the tick (MuJoCo's ``frictionloss`` is
  symmetric and a constraint; Corke's values are not symmetric);
- the safe reaction's gravity compensation is the drive's closed-form G(q) of the plant's
  parameter vector (a real drive holds with its own model too; MuJoCo's gravity from the
  URDF differs from it by under 0.05 N m, test_mujoco_engine.py).

A ``payload`` (kg) is a point mass at the wrist centre (frame 4-6's common origin), fixed
to link 6; ``link_scale`` multiplies every link's mass and inertia (model mismatch). The
``mujoco`` package is imported only here, on first use.
"""

import copy
import hashlib
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.model.params import PARAM_NAMES
from puma_fuzzy_ctc.simulation.drive import N_STATE, Drive

__all__ = ['MujocoEngine', 'import_mujoco', 'ARMATURE_INDEX']

#: Indices of Im1..Im3 in a parameter vector.
ARMATURE_INDEX = tuple(PARAM_NAMES.index(f'Im{k}') for k in (1, 2, 3))
_B = 15       # the drive record's viscous friction field (drive.N_DRIVE layout)


def import_mujoco():
    """Return the ``mujoco`` module, or raise a one-line `UserError` saying how to get it."""
    try:
        import mujoco
    except ImportError:
        raise UserError('the MuJoCo engine needs the mujoco package: pip install mujoco '
                        '(see requirements-core.txt)') from None
    return mujoco


def _scaled_urdf(text, payload, link_scale):
    """Return the URDF text with link masses/inertias scaled and a payload fixed to link 6."""
    root = ET.fromstring(text)
    if link_scale != 1.0:
        for inertial in root.iter('inertial'):
            mass = inertial.find('mass')
            mass.set('value', repr(float(mass.get('value')) * link_scale))
            inertia = inertial.find('inertia')
            for key in ('ixx', 'iyy', 'izz', 'ixy', 'ixz', 'iyz'):
                inertia.set(key, repr(float(inertia.get(key, '0')) * link_scale))
    if payload > 0.0:
        link = ET.SubElement(root, 'link', name='payload')
        inertial = ET.SubElement(link, 'inertial')
        ET.SubElement(inertial, 'origin', xyz='0 0 0', rpy='0 0 0')
        ET.SubElement(inertial, 'mass', value=repr(float(payload)))
        # A small solid sphere's moments (radius 0.03 m): a point mass MuJoCo accepts.
        moment = repr(0.4 * payload * 0.03 ** 2)
        ET.SubElement(inertial, 'inertia', ixx=moment, iyy=moment, izz=moment,
                      ixy='0', ixz='0', iyz='0')
        joint = ET.SubElement(root, 'joint', name='payload_mount', type='fixed')
        ET.SubElement(joint, 'parent', link='link_6')
        ET.SubElement(joint, 'child', link='payload')
        ET.SubElement(joint, 'origin', xyz='0 0 0', rpy='0 0 0')
    for block in root.findall('ros2_control'):      # not MuJoCo's business
        root.remove(block)
    return ET.tostring(root, encoding='unicode')


class MujocoEngine:
    """
    The MuJoCo plant: URDF compiled at construction, stepped with MuJoCo's RK4.

    Parameters
    ----------
    urdf : str or Path, optional
        The robot description (default the package's ``urdf/puma560.urdf``).
    payload : float
        Point mass at the wrist centre, kg (default 0).
    link_scale : float
        Factor on every link's mass and inertia (default 1: the URDF's).

    Raises
    ------
    UserError
        One line: ``mujoco`` missing, or the URDF does not compile (MuJoCo's reason).

    """

    name = 'mujoco'

    def __init__(self, urdf=None, payload=0.0, link_scale=1.0):
        if not (math.isfinite(payload) and payload >= 0):
            raise UserError(f'payload must be a mass >= 0 kg; got {payload!r}')
        if not (math.isfinite(link_scale) and link_scale > 0):
            raise UserError(f'link_scale must be > 0; got {link_scale!r}')
        self.mujoco = import_mujoco()
        if urdf is None:
            from puma_fuzzy_ctc.model.urdf import urdf_file
            urdf = urdf_file()
        self.urdf = Path(urdf)
        self.payload, self.link_scale = float(payload), float(link_scale)
        try:
            text = self.urdf.read_text()
            self.urdf_sha256 = hashlib.sha256(text.encode()).hexdigest()
            self._base = self.mujoco.MjModel.from_xml_string(
                _scaled_urdf(text, self.payload, self.link_scale))
        except (OSError, ET.ParseError, ValueError) as exc:
            reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc)
            raise UserError(f'MuJoCo cannot compile the URDF {self.urdf}: {reason}') from None
        if self._base.nv != 3:
            raise UserError(f'the URDF {self.urdf} has {self._base.nv} moving joints; the '
                            'MuJoCo engine needs the three of the PUMA-560 model')

    def to_dict(self):
        """Return the engine's settings, for a run's settings record."""
        return {'name': self.name, 'mujoco': self.mujoco.__version__, 'urdf': str(self.urdf),
                'urdf_sha256': self.urdf_sha256, 'integrator': 'mjINT_RK4',
                'payload': self.payload, 'link_scale': self.link_scale}

    def model(self, p, drive=None, dt=1e-3, substeps=1):
        """
        Return a compiled `mujoco.MjModel` for one plant and drive.

        ``p``: the plant's parameter vector (its Im1..Im3 become armature); ``drive``: its
        stops become the joint ranges and its viscous friction the joint damping.
        """
        drive = Drive() if drive is None else drive
        mj = self.mujoco
        m = copy.copy(self._base)      # compiled once, in the constructor
        m.opt.timestep = dt / substeps
        m.opt.integrator = mj.mjtIntegrator.mjINT_RK4
        # no constraint at all (the drive's stops act; the URDF has no collision geometry):
        # the solver's bookkeeping alone cost 2-3x the step (measured, docs/drive.md)
        m.opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_LIMIT)
        m.opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_CONSTRAINT)
        # MuJoCo resets a state with a huge or NaN acceleration to the model's home pose and
        # goes on; the drive must see the divergence (apply_stops), not a jump home
        m.opt.disableflags |= int(mj.mjtDisableBit.mjDSBL_AUTORESET)
        m.dof_armature[:] = np.asarray(p, dtype=float)[list(ARMATURE_INDEX)]
        m.dof_damping[:] = drive.viscous
        m.jnt_range[:] = np.column_stack([drive.position_lower, drive.position_upper])
        return m

    def mass_matrix(self, q, p, drive=None):
        """Return MuJoCo's joint-space inertia at ``q`` (armature included), shape (3, 3)."""
        m = self.model(p, drive)
        d = self.mujoco.MjData(m)
        d.qpos[:] = q
        self.mujoco.mj_forward(m, d)
        out = np.zeros((3, 3))
        self.mujoco.mj_fullM(m, d, out)
        return out

    def gravity(self, q, p=None):
        """Return MuJoCo's gravity torque at ``q`` (the bias force at rest), N m."""
        from puma_fuzzy_ctc.model.params import as_param_array
        m = self.model(as_param_array(p))
        d = self.mujoco.MjData(m)
        d.qpos[:] = q
        self.mujoco.mj_forward(m, d)
        return d.qfrc_bias.copy()

    def run_batch(self, mode, q0, qd0, ref_q, ref_qd, ref_qdd, kp, kd, ku, table, p_nom,
                  p_plant, limits, nonlinear, drive, delay, noise, quantum, dt, substeps,
                  q_out, qd_out, tau_out, diverged_step, events):
        """Run every batch element closed loop (arguments as `simulate._simulate_batch`)."""
        for b in range(q0.shape[0]):
            law = (mode, table, p_nom, limits, nonlinear)
            sensed = (noise, quantum, ref_q, ref_qd, ref_qdd)
            gains = np.ascontiguousarray(np.stack([kp[b], kd[b], ku[b]]))
            events[b] = self._run_one(b, law, sensed, gains, q0[b], qd0[b], p_plant[b],
                                      drive, delay, dt, substeps, q_out, qd_out, tau_out,
                                      diverged_step)

    def _run_one(self, b, law, sensed, gains, q0, qd0, pb, d, delay, dt, substeps, q_out,
                 qd_out, tau_out, diverged_step):
        from puma_fuzzy_ctc.simulation.mujoco_kernel import closed_loop_run
        m = self._model_from_record(pb, d, dt, substeps)
        data = self.mujoco.MjData(m)
        x = np.full(N_STATE, np.nan)
        x[0:3], x[3:6] = q0, qd0
        ev = np.zeros(events_len(), dtype=np.int64)
        closed_loop_run(b, law, sensed, gains, x, pb, d, delay, substeps,
                        (m._address, data._address), data_arrays(data), q_out, qd_out,
                        tau_out, diverged_step, ev)
        return ev

    def _step(self, m, data, x, applied, d, coulomb, substeps, x_new, ev):
        """Integrate one tick from ``x`` with ``applied`` held, then the drive's stops."""
        from puma_fuzzy_ctc.simulation.mujoco_kernel import engine_tick
        return engine_tick(x, applied, d, coulomb, substeps, m._address, data._address,
                           *data_arrays(data), x_new, ev)

    def free_motion(self, tau, n_ticks, q0=(0.0, 0.0, 0.0), qd0=(0.0, 0.0, 0.0), p=None,
                    drive=None, dt=1e-3, substeps=1):
        """
        Integrate the arm open loop under the constant torque ``tau`` (through the drive).

        Returns ``(q, qd)``, each of shape (n_ticks + 1, 3), the state at every tick; the
        same as `Plant.step` on the closed form with ``tau`` every tick.
        """
        from puma_fuzzy_ctc.model.params import as_param_array
        from puma_fuzzy_ctc.simulation.drive import drive_torque
        p = as_param_array(p)
        drive = Drive() if drive is None else drive
        d = drive.as_array()
        m = self.model(p, drive, dt, substeps)
        data = self.mujoco.MjData(m)
        x, x_new = np.full(N_STATE, np.nan), np.empty(N_STATE)
        x[0:3], x[3:6] = q0, qd0
        tau, applied = np.asarray(tau, dtype=float), np.empty(3)
        ev = np.zeros(events_len(), dtype=np.int64)
        out = np.empty((n_ticks + 1, 6))
        out[0] = x[0:6]
        for k in range(n_ticks):
            drive_torque(x, tau, False, p, d, applied, ev)
            if not self._step(m, data, x, applied, d, drive.has_friction, substeps, x_new, ev):
                raise FloatingPointError(f'MuJoCo state diverged at tick {k + 1}')
            x[:] = x_new
            out[k + 1] = x[0:6]
        return out[:, 0:3], out[:, 3:6]

    def rollout(self, q0, tau, n_ticks, p=None, dt=1e-3, threads=1):
        """
        Open-loop batch under constant torques with MuJoCo's rollout module (threads).

        No drive: no clamp, stops or friction (the speed figure of `bench core`; equal to
        `free_motion` with ``Drive.unlimited()``). ``q0``, ``tau``: shape (n, 3). Returns
        q of shape (n, n_ticks, 3), the state after each tick.
        """
        from mujoco import rollout as mj_rollout
        from puma_fuzzy_ctc.model.params import as_param_array
        mj = self.mujoco
        m = self.model(as_param_array(p), Drive.unlimited(), dt, 1)
        q0, tau = np.atleast_2d(q0).astype(float), np.atleast_2d(tau).astype(float)
        datas = [mj.MjData(m) for _ in range(max(1, int(threads)))]
        spec = mj.mjtState.mjSTATE_FULLPHYSICS
        state0 = np.empty((q0.shape[0], mj.mj_stateSize(m, spec)))
        for b in range(q0.shape[0]):
            datas[0].qpos[:], datas[0].qvel[:] = q0[b], 0.0
            mj.mj_getState(m, datas[0], state0[b], spec)
        control = np.ascontiguousarray(np.repeat(tau[:, None, :], n_ticks, axis=1))
        state, _ = mj_rollout.rollout(m, datas, state0, control, nstep=n_ticks,
                                      control_spec=mj.mjtState.mjSTATE_QFRC_APPLIED)
        first = 1           # FULLPHYSICS: time, then qpos
        return state[:, :, first:first + 3]

    def _model_from_record(self, pb, d, dt, substeps):
        """`model` for a drive given as its compiled record (as `run_batch` receives it)."""
        drive = Drive(torque_limits=tuple(d[0:3]), position_lower=tuple(d[3:6]),
                      position_upper=tuple(d[6:9]), hold_kp=tuple(d[9:12]),
                      hold_kd=tuple(d[12:15]), viscous=tuple(d[_B:_B + 3]))
        return self.model(pb, drive, dt, substeps)


def events_len():
    """Return the number of the drive's event counters."""
    from puma_fuzzy_ctc.simulation.drive import EVENTS
    return len(EVENTS)


def data_arrays(data):
    """Return MuJoCo data's (qpos, qvel, qfrc_applied), the views the compiled tick fills."""
    return data.qpos, data.qvel, data.qfrc_applied
