"""Open boxes (tuning/studies.py): the at-bound flags and the widening, by hand."""

import pytest

from puma_fuzzy_ctc.errors import UserError
from puma_fuzzy_ctc.tuning.search import default_bounds
from puma_fuzzy_ctc.tuning.studies import (StudySettings, _start_box, _widened, at_bound,
                                           start_boxes_from)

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


def test_a_start_box_is_the_first_rounds_box_of_its_mode_only():
    earlier = {'modes': {'lyapunov': {'bounds': {'kp': [0.5, 50], 'kd': [0.025, 10],
                                                 'ku': [2, 12800]}}}}
    settings = StudySettings(start_boxes=start_boxes_from(earlier))
    assert _start_box('lyapunov', settings) == {'kp': (0.5, 50.0), 'kd': (0.025, 10.0),
                                                'ku': (2.0, 12800.0)}
    assert _start_box('flc', settings) == default_bounds('flc')
    assert settings.to_dict()['start_boxes']['lyapunov']['ku'] == [2.0, 12800.0]


@pytest.mark.parametrize('result', [
    {'tables': {}},                                   # a lyapunov-tables result
    {'modes': {'pd': {'per_seed': []}}},              # no bounds
    {'modes': {'pd': {'bounds': {'kp': [10.0]}}}},    # not [low, high]
    {'modes': {'pd': {'bounds': {'kp': [100.0, 10.0]}}}},
    [1, 2]])
def test_boxes_from_a_result_that_is_not_table2s_is_one_error(result):
    with pytest.raises(UserError, match='--boxes-from'):
        start_boxes_from(result)
