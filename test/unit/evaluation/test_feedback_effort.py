"""The feedback part of the effort (evaluation/effort.py)."""

import numpy as np
import pytest

from puma_fuzzy_ctc.control import default_gains, load_scenario
from puma_fuzzy_ctc.evaluation.effort import effort, feedback_effort
from puma_fuzzy_ctc.evaluation.metrics import tracking_metrics
from puma_fuzzy_ctc.model import dynamics as dyn
from puma_fuzzy_ctc.model.params import as_param_array
from puma_fuzzy_ctc.simulation.simulate import simulate


def test_feedback_part_is_the_torque_minus_the_inverse_dynamics_of_the_reference():
    # oracle: the feed-forward computed here from the model's inverse dynamics, one tick
    # at a time, with the run's states (A_hat(q) q_d'' + N_hat(q, q'))
    res = simulate(load_scenario('ramp', duration=0.4), 'pd', gains=default_gains('pd'))
    p = as_param_array(None)
    ff = np.array([dyn.inverse_terms(*res.q[k], *res.qd[k], *res.qdd_ref[k], p)
                   for k in range(res.t.size)])
    met = tracking_metrics(res.t, res.q, res.q_ref, res.tau - ff)
    expected = np.sqrt(np.sum(met['tau_rms'] ** 2))
    assert float(feedback_effort(res)) == pytest.approx(expected, rel=1e-12)
    assert float(feedback_effort(res)) < float(effort(res))


def test_feedback_effort_keeps_the_batch_shape():
    plants = np.stack([as_param_array(None)] * 2)
    res = simulate(load_scenario('step', duration=0.2), 'flc', plant=plants)
    assert feedback_effort(res).shape == (2,)
