"""The mismatch study: its conditions reach the MuJoCo plant and its table says so."""

import numpy as np
import pytest

from puma_fuzzy_ctc.control import default_gains, load_scenario

pytest.importorskip('mujoco')
from puma_fuzzy_ctc.evaluation.mismatch import (CONDITIONS, mismatch_markdown,  # noqa: E402
                                                mismatch_study)


@pytest.fixture(scope='module')
def result():
    scn = load_scenario('ramp', duration=1.0)
    return mismatch_study({'default': {'pd': default_gains('pd')}}, [scn])


def _row(result, cond):
    return next(r for r in result['rows'] if r['condition'] == cond)


def test_every_condition_runs_and_records_its_engine(result):
    assert [r['condition'] for r in result['rows']] == list(CONDITIONS)
    per = result['settings']['per_condition']
    assert per['payload']['engine']['payload'] == 2.5
    assert per['links -30 %']['engine']['link_scale'] == pytest.approx(0.7)
    assert per['friction']['drive']['viscous'][0] > 0
    assert per['mujoco']['drive']['viscous'] == [0.0, 0.0, 0.0]


def test_what_the_model_leaves_out_costs_tracking(result):
    """
    A ramp the nominal-model pd tracks against MuJoCo tracks worse under each mismatch.

    Friction the law does not know, a payload it does not know and heavier links all
    need torque the law does not provide, so the IAE summed over the links grows; the
    payload and heavier links also need more RMS torque at joint 2 (the gravity-loaded
    one) once the PD term has absorbed the error.
    """
    base = _row(result, 'mujoco')
    for cond in ('friction', 'payload', 'links +30 %', 'all +30 %'):
        assert sum(_row(result, cond)['iae']) > sum(base['iae']), cond
    for cond in ('payload', 'links +30 %'):
        assert _row(result, cond)['tau_rms'][1] > base['tau_rms'][1], cond


def test_markdown_has_a_row_per_run(result):
    text = mismatch_markdown(result)
    assert len([line for line in text.splitlines() if line.startswith('| ramp')]) == \
        len(CONDITIONS)
    assert np.isfinite(sum(_row(result, 'all -30 %')['iae']))
