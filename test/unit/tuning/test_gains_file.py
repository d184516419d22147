"""
Tests of the tuner's gains file (`puma_fuzzy_ctc.tuning.gains_file`).

Reference: `control.load_gains`, the reader of the controller node and ``compare --gains``,
must read back exactly the gains of the result written.
"""

import pytest
import yaml

from puma_fuzzy_ctc.control.laws import load_gains
from puma_fuzzy_ctc.tuning.cost import TuningCost
from puma_fuzzy_ctc.tuning.gains_file import write_gains_yaml
from puma_fuzzy_ctc.tuning.search import tune


@pytest.fixture(scope='module')
def result():
    return tune('flc', population=9, generations=2, seed=3, cost=TuningCost('flc', duration=0.3))


def test_written_gains_read_back_with_load_gains(tmp_path, result):
    path = tmp_path / 'g.yaml'
    write_gains_yaml(path, result, default_cost=1.5, command={'command': 'tune'})
    assert load_gains(path, 'flc') == result.gains
    data = yaml.safe_load(path.read_text())
    assert data['seed'] == 3 and data['settings']['seed'] == 3
    assert data['cost'] == result.cost and data['default_gains_cost'] == 1.5
    assert data['history'] == [float(h) for h in result.history]
    assert data['settings']['cost']['duration'] == 0.3
    assert data['command'] == {'command': 'tune'}


def test_missing_directory_is_a_one_line_error(tmp_path, result):
    with pytest.raises(ValueError, match='does not exist'):
        write_gains_yaml(tmp_path / 'nope' / 'g.yaml', result)


def _g(x):
    return {'kp': [x, x + 1, x + 2], 'kd': [x / 10] * 3, 'ku': [x * 2] * 3}


@pytest.mark.parametrize('writer', ['table2', 'tuning_study'])
def test_every_writer_of_gains_files_is_read_back_by_the_one_reader(tmp_path, writer):
    """The study writers go through `gains_document` too: `load_gains` reads each mode."""
    from puma_fuzzy_ctc.control.gains import gains_file_modes
    from puma_fuzzy_ctc.tuning.gains_file import dump_gains_yaml
    from puma_fuzzy_ctc.tuning.reports import best_gains_yaml
    from puma_fuzzy_ctc.tuning.study import DEFAULT_VARIANT, tuned_gains_file
    if writer == 'table2':   # each mode's lowest-cost seed
        result = {'settings': {'seeds': [0, 1]}, 'modes': {
            'pd': {'gains': {'0': {**_g(3.0), 'cost': 2.0}, '1': {**_g(5.0), 'cost': 1.0}}},
            'flc': {'gains': {'0': {**_g(7.0), 'cost': 0.5}, '1': {**_g(9.0), 'cost': 0.9}}}}}
        text, expected = best_gains_yaml(result), {'pd': _g(5.0), 'flc': _g(7.0)}
    else:
        data = {'settings': {}, 'default': {'pd': 3.0}, 'runs': {'pd': {DEFAULT_VARIANT: [
            {'gains': _g(4.0), 'cost': 1.5, 'seed': 0},
            {'gains': _g(6.0), 'cost': 0.5, 'seed': 1}]}}}
        text, expected = dump_gains_yaml(tuned_gains_file(data)), {'pd': _g(6.0)}
    path = tmp_path / 'g.yaml'
    path.write_text(text)
    assert set(gains_file_modes(path)) == set(expected)
    for mode, g in expected.items():
        assert load_gains(path, mode).to_dict() == g
