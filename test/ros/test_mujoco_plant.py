"""
The plant node with ``engine: mujoco``: a lockstep run against the offline MuJoCo run.

Real processes in the test's own ROS domain (harness.py), bounded waits. The plant node
runs the same `Plant` stepper as the offline `simulate(..., engine='mujoco')` (drive,
MuJoCo's RK4, stops), so the lockstep run reproduces the offline one to rounding; against
the closed-form plant it differs by what the URDF's link parameters differ
(test/unit/simulation/test_mujoco_engine.py).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from puma_fuzzy_ctc.bags import read_run
from puma_fuzzy_ctc.control.reference import load_scenario
from puma_fuzzy_ctc.graph.launcher import run_graph
from puma_fuzzy_ctc.simulation.simulate import simulate
from puma_fuzzy_ctc.wire import PLANT_STATUS

pytest.importorskip('mujoco')


def test_lockstep_mujoco_run_is_the_offline_mujoco_run(tmp_path, domain_id):
    """
    1 s pd step, lockstep, plant engine mujoco.

    Against the offline MuJoCo simulation: 1e-6 rad (the same compiled law and drive and
    the same MuJoCo step on the same float64 states; only rounding may differ). Against
    the closed form: within 1e-2 rad on joints 2 and 3 (the waist carries the URDF's
    heavier a11) and not equal (the engine really changed).
    """
    duration = 1.0
    scenario = load_scenario('step', duration=duration)
    out = run_graph(tmp_path / 'bag', 'pd', scenario, duration, 'lockstep',
                    domain_id=domain_id, connect_timeout=60.0,
                    plant_parameters={'engine': 'mujoco'})
    assert out.returncodes and all(c == 0 for c in out.returncodes.values())
    plant = out.diagnostics[PLANT_STATUS]
    assert plant['lockstep_timeouts'] == '0' and plant['holds'] == '0'
    run = read_run(out.bag, require=('joint_states', 'commands', 'reference'))
    n = int(round(duration / 1e-3)) + 1
    assert run.t.size == n, run.warnings
    offline = simulate(scenario, 'pd', engine='mujoco')
    assert_allclose(run.q, offline.q, rtol=0, atol=1e-6)
    closed = simulate(scenario, 'pd')
    gap = np.abs(run.q - closed.q).max(axis=0)
    assert gap[1] < 1e-2 and gap[2] < 1e-2, gap
    assert gap.max() > 1e-5, gap
