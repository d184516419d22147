"""
The plant node with ``engine: mujoco``: lockstep runs against the offline MuJoCo runs.

Real processes in the test's own ROS domain (harness.py), bounded waits. The plant node
runs the same `Plant` stepper as the offline `simulate(..., engine='mujoco')` (drive,
MuJoCo's RK4, stops), so the lockstep run reproduces the offline one to rounding; against
the closed-form plant it differs by the URDF's three-figure link parameters and MuJoCo's
own step (test/unit/simulation/test_mujoco_engine.py).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from puma_fuzzy_ctc.simulation.simulate import simulate

from harness import lockstep_run

pytest.importorskip('mujoco')


@pytest.mark.parametrize('mode, name', [('pd', 'step'), ('lyapunov', 'step'), ('flc', 'ramp')])
def test_lockstep_mujoco_run_is_the_offline_mujoco_run(tmp_path, domain_id, mode, name):
    """
    5 s, lockstep, plant engine mujoco: each mode once, both references.

    Against the offline MuJoCo simulation: 1e-6 rad (the same compiled law and drive and
    the same MuJoCo step on the same float64 states; only rounding may differ). Against
    the closed form: within 1e-2 rad on every joint (issue 21; offline at most 6.6e-4 rad,
    on the waist's step) and not equal (the engine really changed).
    """
    scenario, _, run = lockstep_run(tmp_path, mode, 5.0, domain_id, scenario=name,
                                    plant_parameters={'engine': 'mujoco'})
    offline = simulate(scenario, mode, engine='mujoco')
    assert_allclose(run.q, offline.q, rtol=0, atol=1e-6)
    closed = simulate(scenario, mode)
    gap = np.abs(run.q - closed.q).max(axis=0)
    print(f'\n{mode} {name}: lockstep MuJoCo vs closed form, max |dq| per joint {gap}')
    assert gap.max() < 1e-2, gap
    assert gap.max() > 1e-6, gap
