"""Open boxes (tuning/studies.py): the at-bound flags and the widening, by hand."""

import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.tuning.studies import StudySettings, _widened, at_bound

BOX = {'kp': (1.0, 100.0), 'kd': (0.1, 10.0)}


def test_at_bound_is_within_two_percent_of_either_bound():
    gains = {'kp': [1.019, 1.021, 98.1], 'kd': [9.79, 0.5, 0.102]}
    flags = at_bound(gains, BOX)
    # 1.019 <= 1.02 (low), 1.021 > 1.02, 98.1 >= 98 (high); 9.79 < 9.8, 0.102 <= 0.102
    assert flags == {'kp': ['low', None, 'high'], 'kd': [None, None, 'low']}


def test_widened_moves_only_the_touched_bounds_out():
    flags = [{'kp': ['low', None, None], 'kd': [None, None, None]},
             {'kp': [None, None, None], 'kd': [None, 'high', None]}]
    assert _widened(BOX, flags, 4.0) == {'kp': (0.25, 100.0), 'kd': (0.1, 40.0)}


@pytest.mark.parametrize('kw', [{'open_rounds': -1}, {'open_factor': 1.0},
                                {'test': 'sign'}])
def test_bad_open_box_or_test_settings(kw):
    with pytest.raises(UserError):
        StudySettings(**kw).validate()
