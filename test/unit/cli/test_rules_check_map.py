"""``puma-fuzzy-ctc rules --check-map``: the JSON a reviewer reads, and its option checks."""

import json

import pytest

from puma_fuzzy_ctc.cli.main import main
from puma_fuzzy_ctc.control.fuzzy import lyapunov_table, standard_table
from puma_fuzzy_ctc.control.lyapunov import ADMISSIBLE_TABLES
from puma_fuzzy_ctc.control.lyapunov_map import check_map


def test_check_map_writes_the_share_of_the_chosen_table(tmp_path, capsys):
    out = tmp_path / 'map.json'
    assert main(['rules', '--mode', 'standard', '--check-map', '--grid', '41',
                 '--json', str(out)]) == 0
    data = json.loads(out.read_text())
    assert data['table'] == 'flc' and data['grid']['points_per_axis'] == 41
    assert data['positive_share'] == check_map(standard_table(), 41)['positive_share']
    assert f"{data['positive_share']:.4f}" in capsys.readouterr().out


def test_check_map_all_tables_covers_every_shipped_rule_file(tmp_path):
    out = tmp_path / 'map.json'
    assert main(['rules', '--check-map', '--all-tables', '--grid', '21',
                 '--json', str(out)]) == 0
    tables = json.loads(out.read_text())['tables']
    assert set(tables) == {'flc', 'lyapunov'} | {f'config/rules/{n}.yaml'
                                                 for n in ADMISSIBLE_TABLES}
    # least_action.yaml is the lyapunov table, so the two checks agree exactly
    assert tables['config/rules/least_action.yaml']['positive_share'] == \
        check_map(lyapunov_table(), 21)['positive_share'] == tables['lyapunov']['positive_share']


@pytest.mark.parametrize('argv', [['--json', 'x.json'], ['--all-tables']])
def test_map_options_without_check_map_are_refused(argv, capsys):
    assert main(['rules'] + argv) == 2
    assert '--check-map' in capsys.readouterr().err
