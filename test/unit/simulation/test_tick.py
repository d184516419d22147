"""
`puma_fuzzy_ctc.simulation.tick.check_tick`: the one check of ``dt`` and ``substeps``.

Every entry point that integrates the arm refuses the same values with the same one line.
"""

import numpy as np
import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.simulation.tick import check_tick

BAD_DT = [0.0, -1e-3, float('nan'), float('inf'), '0.001', None, True]
BAD_SUBSTEPS = [0, -1, 2.5, float('nan'), float('inf'), '4', None, True]


@pytest.mark.parametrize('dt, substeps, expected', [
    (1e-3, 1, (1e-3, 1)), (np.float64(5e-4), np.int64(4), (5e-4, 4)), (2e-3, 2.0, (2e-3, 2)),
])
def test_good_values_come_back_as_float_and_int(dt, substeps, expected):
    got = check_tick(dt, substeps)
    assert got == expected
    assert type(got[0]) is float and type(got[1]) is int


@pytest.mark.parametrize('dt', BAD_DT)
def test_bad_dt(dt):
    with pytest.raises(UserError, match=r'^dt must be > 0 \(a finite tick length, s\); got '):
        check_tick(dt, 1)


@pytest.mark.parametrize('substeps', BAD_SUBSTEPS)
def test_bad_substeps(substeps):
    with pytest.raises(UserError, match=r'^substeps must be a positive integer; got '):
        check_tick(1e-3, substeps)


def test_prefix_names_the_option():
    with pytest.raises(UserError, match=r'^--substeps must be a positive integer; got 0$'):
        check_tick(1e-3, 0, prefix='--')


def _plant(dt, substeps):
    from puma_fuzzy_ctc.simulation.drive import Plant
    Plant(dt=dt, substeps=substeps)


def _simulate(dt, substeps):
    from puma_fuzzy_ctc.control.reference import Scenario
    from puma_fuzzy_ctc.simulation.simulate import simulate
    scenario = Scenario.from_dict('small', {'kind': 'step', 'start': [0.0, 0.0, 0.0],
                                            'target': [0.1, 0.0, 0.0], 'duration': 0.01})
    simulate(scenario, 'pd', dt=dt, substeps=substeps)


def _comparison(dt, substeps):
    from puma_fuzzy_ctc.evaluation.comparison import ComparisonConfig
    ComparisonConfig(dt=dt, substeps=substeps).validate()


@pytest.mark.parametrize('entry', [_plant, _simulate, _comparison],
                         ids=['Plant', 'simulate', 'ComparisonConfig'])
@pytest.mark.parametrize('dt, substeps, match', [
    (1e-3, 2.5, 'substeps must be a positive integer; got 2.5'),
    (float('nan'), 1, 'dt must be > 0 .*; got nan'),
])
def test_every_entry_point_refuses_the_same_values(entry, dt, substeps, match):
    with pytest.raises(UserError, match=match) as err:
        entry(dt, substeps)
    assert '\n' not in str(err.value)
