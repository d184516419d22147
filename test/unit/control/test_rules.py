"""Rule tables as data: the YAML rule-file format, its validation and the controller's use."""

import numpy as np
import pytest
import yaml
from numpy.testing import assert_array_equal

from puma_fuzzy_ctc.control import ComputedTorqueController, FuzzyPD
from puma_fuzzy_ctc.control.fuzzy import SET_NAMES, lyapunov_table, standard_table
from puma_fuzzy_ctc.control.rules import (format_rules_yaml, load_rule_table, parse_rule_table,
                                          resolve_rules, rule_table_for)
from puma_fuzzy_ctc.errors import UserError


def _write(tmp_path, data, name='rules.yaml'):
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else yaml.safe_dump(data))
    return path


@pytest.mark.parametrize('table', [standard_table(), lyapunov_table()])
def test_yaml_round_trip(tmp_path, table):
    path = _write(tmp_path, format_rules_yaml(table, name='x'))
    assert_array_equal(load_rule_table(path), table)


def test_yaml_layout_rows_are_the_error_set():
    # rows = x1 (error), columns = x2 (error rate): the PB row of the standard table reads
    # Z (with x2 = NB) then PS, PM, PB...; the NB column reads NB, NB, NB, NB, NM, NS, Z
    data = yaml.safe_load(format_rules_yaml(standard_table()))
    assert list(data['rules']) == list(SET_NAMES)
    assert data['columns'] == list(SET_NAMES)
    assert data['rules']['PB'] == ['Z', 'PS', 'PM', 'PB', 'PB', 'PB', 'PB']
    assert [data['rules'][r][0] for r in SET_NAMES] == ['NB', 'NB', 'NB', 'NB', 'NM', 'NS', 'Z']


def test_list_of_rows_is_accepted():
    rows = [[SET_NAMES[k] for k in row] for row in lyapunov_table()]
    assert_array_equal(parse_rule_table({'rules': rows}), lyapunov_table())


def _rows():
    return {r: [SET_NAMES[k] for k in row] for r, row in zip(SET_NAMES, standard_table())}


@pytest.mark.parametrize('value, what', [('XL', "unknown label 'XL'"),
                                         ('pb', "unknown label 'pb'"),
                                         (float('nan'), 'non-finite number nan'),
                                         (float('inf'), 'non-finite number inf'),
                                         (3, 'unknown label 3'),
                                         (None, 'got None')])
def test_bad_entry_names_row_and_column(tmp_path, value, what):
    rules = _rows()
    rules['NS'][4] = value
    path = _write(tmp_path, {'rules': rules})
    with pytest.raises(UserError) as err:
        load_rule_table(path)
    msg = str(err.value)
    assert '\n' not in msg
    assert 'row NS, column PS' in msg and what in msg and str(path) in msg


def test_short_row(tmp_path):
    rules = _rows()
    rules['PM'] = rules['PM'][:6]
    with pytest.raises(UserError, match=r'row PM must list 7 labels \(columns NB..PB\); got 6'):
        load_rule_table(_write(tmp_path, {'rules': rules}))


def test_missing_row(tmp_path):
    rules = _rows()
    del rules['Z']
    with pytest.raises(UserError, match=r'rules must have the 7 rows NB NM NS Z PS PM PB'):
        load_rule_table(_write(tmp_path, {'rules': rules}))


def test_wrong_columns(tmp_path):
    with pytest.raises(UserError, match=r'columns must be'):
        load_rule_table(_write(tmp_path, {'columns': list(reversed(SET_NAMES)),
                                          'rules': _rows()}))


@pytest.mark.parametrize('text, match', [
    ('rules: [', 'is not valid YAML'),
    ('- 1\n- 2\n', 'needs a "rules" mapping'),
    ('rules: {}\nextra: 1\n', r"unknown keys \['extra'\]"),
    ('rules: 5\n', 'rules must be a mapping of the 7 rows'),
])
def test_bad_files(tmp_path, text, match):
    with pytest.raises(UserError, match=match):
        load_rule_table(_write(tmp_path, text))


@pytest.mark.parametrize('text, key', [
    ('columns: 5\nrules: {}\n', 'columns must be a list of the 7 labels .*; got 5'),
    ('columns: {NB: 1}\nrules: {}\n', 'columns must be a list of the 7 labels'),
    ('columns: NB\nrules: {}\n', "columns must be a list of the 7 labels .*; got 'NB'"),
    ('rules: [1, 2\n', 'is not valid YAML at line 2, column 1: expected'),
])
def test_bad_file_shapes_are_one_line_user_errors(tmp_path, text, key):
    with pytest.raises(UserError, match=key) as info:
        load_rule_table(_write(tmp_path, text))
    assert '\n' not in str(info.value)


def test_missing_file(tmp_path):
    with pytest.raises(UserError, match=r'cannot read rule file'):
        load_rule_table(tmp_path / 'nope.yaml')


def test_resolve_names_files_and_tables(tmp_path):
    assert_array_equal(resolve_rules(None, 'lyapunov'), lyapunov_table())
    assert_array_equal(resolve_rules(None, 'flc'), standard_table())
    assert_array_equal(resolve_rules('standard', 'lyapunov'), standard_table())
    assert_array_equal(resolve_rules('flc', 'lyapunov'), standard_table())
    assert_array_equal(resolve_rules('lyapunov', 'flc'), lyapunov_table())
    path = _write(tmp_path, format_rules_yaml(lyapunov_table()))
    assert_array_equal(resolve_rules(str(path), 'flc'), lyapunov_table())
    assert_array_equal(resolve_rules(path, 'flc'), lyapunov_table())
    assert_array_equal(resolve_rules(lyapunov_table(), 'flc'), lyapunov_table())
    assert_array_equal(rule_table_for('pd'), standard_table())


def test_controller_with_rules_equals_the_other_mode():
    rng = np.random.default_rng(3)
    state = [rng.uniform(-1, 1, (50, 3)) for _ in range(5)]
    a = ComputedTorqueController('flc', rules='lyapunov')(*state)
    b = ComputedTorqueController('lyapunov')(*state)
    assert_array_equal(a, b)
    assert not np.array_equal(a, ComputedTorqueController('flc')(*state))


def test_a_custom_table_serves_only_the_mode_it_was_given_for():
    # issue 22: `--rules FILE` must not turn flc into lyapunov when it was meant for one mode
    rng = np.random.default_rng(4)
    state = [rng.uniform(-1, 1, (20, 3)) for _ in range(5)]
    ctrl = ComputedTorqueController('pd', rules='lyapunov')
    assert_array_equal(ctrl(*state), ComputedTorqueController('pd')(*state))
    ctrl.set_mode('flc')
    assert_array_equal(ctrl.table, standard_table())
    ctrl = ComputedTorqueController('lyapunov', rules='flc')
    assert_array_equal(ctrl.table, standard_table())
    ctrl.set_mode('flc')
    ctrl.set_mode('lyapunov')
    assert_array_equal(ctrl.table, standard_table())   # back to the mode it was given for
    ctrl.set_rules(lyapunov_table())
    ctrl.set_mode('flc')
    assert_array_equal(ctrl.table, standard_table())


def test_set_rules_checks_first_and_keeps_the_old_table(tmp_path):
    ctrl = ComputedTorqueController('flc')
    bad = _write(tmp_path, 'rules: 5\n')
    with pytest.raises(UserError):
        ctrl.set_rules(bad)
    assert_array_equal(ctrl.table, standard_table())
    ctrl.set_rules(lyapunov_table())
    assert_array_equal(ctrl.table, lyapunov_table())
    ctrl.set_rules(None)
    assert_array_equal(ctrl.table, standard_table())


def test_fuzzy_map_of_a_loaded_table(tmp_path):
    path = _write(tmp_path, format_rules_yaml(lyapunov_table()))
    x = np.linspace(-6, 6, 13)
    assert_array_equal(FuzzyPD(load_rule_table(path)).evaluate(x, x[::-1]),
                       FuzzyPD('lyapunov').evaluate(x, x[::-1]))
