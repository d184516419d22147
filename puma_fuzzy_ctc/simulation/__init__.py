"""
Simulation: the arm behind its drive, driven by a controller at 1 kHz, batched.

``drive`` is the arm's drive, one compiled tick shared by everything that moves the arm:
torque clamp, RK4 integration, hard stops and the safe reaction (brake and hold on command
loss), and what a real arm adds (joint friction, command delay); ``sensor`` adds noise and
encoder quantisation to what the controller reads. ``stepper`` holds `Plant`, the
single-arm stepper the ROS plant node runs. ``simulate`` runs a scenario closed loop for a
whole batch of gains and plant draws in one compiled call (`simulate`, `SimResult`) on that
same tick, so an offline run and a lockstep ROS run integrate with the same code and the
same stops. ``mujoco_engine`` puts MuJoCo, compiled from the package's URDF, behind the
same drive (imported only when asked for: ``mujoco`` is an optional dependency).
"""

from puma_fuzzy_ctc.simulation.drive import (DEFAULT_DT, DEFAULT_SUBSTEPS, DIVERGENCE_LIMITS,
                                             HOLD_KD, HOLD_KP, Drive)
from puma_fuzzy_ctc.simulation.sensor import Sensor
from puma_fuzzy_ctc.simulation.simulate import ENGINES, SimResult, simulate
from puma_fuzzy_ctc.simulation.stepper import Plant

__all__ = ['simulate', 'SimResult', 'Plant', 'Drive', 'Sensor', 'ENGINES', 'DEFAULT_DT',
           'DEFAULT_SUBSTEPS', 'DIVERGENCE_LIMITS', 'HOLD_KP', 'HOLD_KD']
