"""
`puma_fuzzy_ctc.errors.yaml_problem` and the YAML loaders that use it (issue 23, item 3).

Every loader of a user's YAML file reports a file that does not parse the same way: one line
naming the file, the line and column, the parser's problem and the fix. The positions
expected below are counted by hand in the documents (1-based), not taken from PyYAML.
"""

import pytest
import yaml

from puma_fuzzy_ctc.errors import BagError, LaunchError, UserError, yaml_problem

#: '@' is a reserved indicator: it cannot start a token; it is the 6th character of line 2.
BAD = 'name: x\nkey: @oops\n'
WHERE = 'at line 2, column 6'
PROBLEM = "found character '@' that cannot start any token"


def _error(text):
    with pytest.raises(yaml.YAMLError) as err:
        yaml.safe_load(text)
    return err.value


def test_one_line_with_file_position_problem_and_fix():
    exc = _error(BAD)
    assert str(exc).count('\n') >= 3        # what the helper exists for: PyYAML's is several
    line = yaml_problem("gains file 'g.yaml'", exc, 'quote the value')
    assert line == f"gains file 'g.yaml' is not valid YAML {WHERE}: {PROBLEM}; quote the value"


def test_tab_indentation_points_at_the_tab():
    # a tab at the start of line 3 (YAML forbids tabs in indentation)
    line = yaml_problem('f', _error('a:\n  b: 1\n\tc: 2\n'))
    assert 'at line 3, column 1' in line and '\n' not in line, line


def test_unclosed_flow_points_at_the_end_of_the_document():
    # '[1, 2' never closes: the parser finds the stream's end, at line 2, column 1
    line = yaml_problem('f', _error('a: [1, 2\n'))
    assert line.startswith("f is not valid YAML at line 2, column 1: expected ',' or ']'")


def test_reader_error_names_the_character_and_its_position():
    # BEL (U+0007) is outside YAML's printable set: the 4th character of the stream
    line = yaml_problem('f', _error('a: \x07\n'))
    assert line.startswith('f is not valid YAML at character 4: unacceptable character '
                           '#x0007'), line
    assert '\n' not in line


def test_an_error_without_mark_still_gives_one_line():
    line = yaml_problem('f', yaml.YAMLError('first\nsecond'), 'do x')
    assert line == 'f is not valid YAML: first; do x'


def _write(tmp_path, name='bad.yaml'):
    path = tmp_path / name
    path.write_text(BAD)
    return path


def _parameter_set(tmp_path):
    from puma_fuzzy_ctc.model.params import load_parameter_set
    load_parameter_set(_write(tmp_path))


def _gains(tmp_path):
    from puma_fuzzy_ctc.control.gains import load_gains
    load_gains(_write(tmp_path), 'pd')


def _rules(tmp_path):
    from puma_fuzzy_ctc.control.rules import load_rule_table
    load_rule_table(_write(tmp_path))


def _scenarios(tmp_path):
    from puma_fuzzy_ctc.control.reference import load_scenario
    load_scenario('step', path=_write(tmp_path))


def _params_file(tmp_path):
    from puma_fuzzy_ctc.graph.params_file import check_params_file
    check_params_file(_write(tmp_path))


def _schema_gains_file(tmp_path):
    from puma_fuzzy_ctc.graph.schema import ControllerConfig
    ControllerConfig.from_parameters({'gains_file': str(_write(tmp_path))})


def _bag_metadata(tmp_path):
    from puma_fuzzy_ctc.bags.storage import metadata
    _write(tmp_path, 'metadata.yaml')
    metadata(tmp_path)


def _scenario_argument(tmp_path):
    from puma_fuzzy_ctc.cli._bag_args import scenario_from_arg
    scenario_from_arg(str(_write(tmp_path)))


@pytest.mark.parametrize('load, error', [
    (_parameter_set, UserError), (_gains, UserError), (_rules, UserError),
    (_scenarios, UserError), (_params_file, LaunchError), (_schema_gains_file, UserError),
    (_bag_metadata, BagError), (_scenario_argument, UserError),
], ids=lambda v: getattr(v, '__name__', '').strip('_'))
def test_every_yaml_loader_reports_one_line(tmp_path, load, error):
    with pytest.raises(error) as err:
        load(tmp_path)
    text = str(err.value)
    assert '\n' not in text, text
    assert 'bad.yaml' in text or 'metadata.yaml' in text, text
    assert f'is not valid YAML {WHERE}: {PROBLEM}; ' in text, text
